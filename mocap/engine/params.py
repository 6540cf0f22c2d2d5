"""The engine's settings (:class:`EngineParams`), one frozen record checked on
creation; the defaults are the ones ``kickcap eval`` measured best.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from mocap.errors import InputError

LIMB_METHODS = ("paper", "bones", "ik")
TRUNK_METHODS = ("hull", "paper")


@dataclass(frozen=True)
class EngineParams:
    """Engine settings; defaults are the ones measured by ``kickcap eval``.

    Attributes:
        limb_method: ``"paper"`` (arc inside every silhouette, midpoint), ``"bones"``
            (bone lines scored against the silhouettes, the paper's future work) or
            ``"ik"`` (analytic IK, the baseline). ``"bones"`` is the default: on studio
            takes of kick, walk, punch and dance_a (``kickcap eval``) its elbows and
            knees came out nearer the truth than the paper's arc midpoint.
        ankle_turns: the ankle's turns, degrees from its rest (plantar flexion negative:
            the toe pointed), whose circles a knee is searched on too
            (:func:`mocap.fusion.legs.knee_toe_lengths`); () searches the flat foot's
            only. On the tuning varieties' kicks (1-16, 17-32) the knees' medians came
            74/72 -> 60/60 and 63/68 -> 60/60 mm.
        ankle_cost: what the farthest of ``ankle_turns`` costs a knee candidate (a share
            of its bone samples; nearer turns in proportion); 0.05 and 0.2 measured worse
            than 0.1 (knees 64/59 and 65/60 against 61/59 mm on varieties 1-16, with the
            other circles searched every 7.5 degrees).
        knees_from_toes, knee_shin, knee_plateau, knee_anchor: the knee's circles are
            drawn to the finished toe tips (``knees_from_toes``; before: the views'
            foot points, 4-7 cm behind and 2-4 cm below the tip), a candidate's far bone
            line runs down the shin to the ankle and on to the foot's middle
            (``knee_shin``, :func:`mocap.fusion.limbs.ankle_points`; the straight line
            to the toe tip passes in front of the shin), the best candidate is moved to
            the middle of the run about it that scores within ``knee_plateau`` of it
            (:func:`mocap.fusion.limbs.plateau_middle`; None: not moved), and a
            candidate loses ``knee_anchor`` per half turn from the analytic-IK knee (0:
            the IK knee, bent forward over the hip-toe line, is in front of the shin of
            a standing leg, the wrong side of the circle). On the tuning varieties
            (4 s) the knees' medians over the takes 59/60 -> 57/52 mm (35-118, kick and
            walk), 68/56 -> 57/52 (7-16, kick), 69/66 -> 58/69 (1-6, kick and
            dance_a); offline, on eight tuning takes, each part alone gave less.
        elbow_plateau, elbow_anchor: the same for the elbows (None and 0.2: the
            elbows as before). Measured and not kept: 0.1 and 0.0 took the elbows'
            medians over varieties 7-16's kicks 65/68 -> 75/85 mm.
        elbow_view_floor, elbow_views_below: where no elbow candidate's bone lines
            reach ``elbow_views_below`` of their samples inside every silhouette at
            once, they are scored by the geometric mean over the views of each view's
            share, floored at ``elbow_view_floor``
            (:func:`mocap.fusion.limbs.search_bone_lines`); None: never (as the knees).
            On the tuning varieties' kicks (4 s) the elbows' mean of medians came
            150/145 -> 138/128 mm (1-16) and 130/121 -> 110/102 (17-32). The geometric
            mean always: 138/134 and 107/102, but the own look's dance_a left elbow
            p95 101 -> 308 mm (held across the chest, put inside it); below 0.5 and
            0.7: 147/139, 112/115 and 147/130, 111/105. Floors 0.05 and 0.01 gave
            the same within 7 mm as 0.2. The knees scored so (always): 60/60 -> 69/62
            and 60/60 -> 67/70.
        hand_rule_width: the hand rule's threshold, in shoulder widths.
        max_stereo_error: reprojection error (px) above which a stereo pair is
            not trusted.
        lost_after: frames without a head estimate before tracking is declared lost.
        facing_reset_after: frames with nobody in view after which the facing from
            before is forgotten: the person is taken to come back facing the arc, as in
            the initial pose (a shorter gap keeps it).
        threads: threads for the per-camera analysis (1: all in the calling thread;
            measured: no faster, the interpreter lock binds the analysis); not used
            with ``processes=2``.
        processes: 2 analyses the top camera and some side cameras (half the work,
            :func:`mocap.engine.analysis.child_share`) in a child process
            (:class:`mocap.engine.workers.ViewWorker`), the same records faster on two cores;
            close the engine (or use ``with``) to stop it.
        round_below: top-view elongation under which the body's direction is not
            updated (fully trusted from ``round_below + 0.4``).
        elbow_margin: a hand found where a forearm's skin blob ends is moved to the
            blob's far end when it sits this much (m) nearer the upper arm's length
            from the shoulder than that end does (it is the elbow).
        skin_trust, skin_explain: a view's skin blobs are believed once their share
            ending within ``skin_explain`` m of the hands the contours confirm is
            ``skin_trust`` or more (:class:`mocap.fusion.hands.SkinTrust`; 0: every
            view's, as before). On 33 tuning takes 79 % of the hands the blobs gave
            were more than 150 mm off, on the studio's own look 6 %.
        min_hand_views: a hand seen by fewer views is believed only within
            ``pair_radius`` metres of its previous position (else: not visible).
        trunk: ``"hull"`` (the trunk and its facing from the visual hull around the
            last torso, :func:`mocap.fusion.hull.find_trunk`: beyond the paper) or
            ``"paper"`` (the silhouette centroids, the top view's principal axis and
            its arm-free core). ``"hull"`` is the default: measured by ``kickcap
            eval``, it places the trunk several times nearer the truth.
        trunk_radius: the hull sphere's radius, in units of ``shoulder_height`` (half
            the trunk's length).
        hull_miss_share: the share of the views whose silhouette may rule a point out
            and it still counts as in the trunk's hull (rounded down:
            :func:`mocap.fusion.hull.misses_allowed`; 0, the strict hull).
        hull_retry_share: where that hull holds no trunk near the last one, the
            search is tried again with this share (not above ``hull_miss_share``: never).
            On varieties 1-16 (kick, 4 s) the mean of the pooled medians 112 -> 106 mm
            (variety 6, whose torso slid to the floor, 169 -> 72; the others unchanged).
        trunk_from_head: metres the hull trunk may slide along its axis to where the
            body's lengths put it below the head top (:func:`mocap.fusion.trunk.hull_trunk`;
            0: where the hull's centroid is), less ``trunk_slack`` metres. The slack
            was 0.05 until the head's distance from the mid-shoulder point was taken
            whichever way the neck bends (before, along the axis only): then, on
            varieties 1-16 and 17-32 (kick, 4 s), the median of the pooled medians
            59.6 -> 48.0 and 63.8 -> 46.7 mm (torso 46 -> 20 and 48 -> 23 mm: it had
            sat 34 mm high, median over the frames of 1-16); a slack of 0.02 gave 52.3 on
            1-16 (torso 28).
        trunk_elongation: where the hull's trunk is less elongated than this (its
            spread along the longest axis over the next's) and no head top lies at that
            axis' end, the trunk keeps the last frame's axis
            (:func:`mocap.fusion.hull.find_trunk`'s ``prior_up``); 0: always the hull's
            longest axis, as before the twenty-ninth session (docs/design.md, section 6).

    ``hull_miss_share``, ``trunk_from_head`` and ``trunk_slack`` were chosen on studio
    varieties 11-14 (walk and kick, 4 s; never on 1000 and up) and the studio's own look
    (20 s takes): the median of the eight variety takes' pooled medians went 121 -> 64 mm
    (hull votes alone 101; the head without slack 51, but it moved the own look's punch
    hands p95 98 -> 294 mm: a lean puts the head off the trunk's axis), the own look
    within 3 mm of before on every figure.
        floor_test: ask the other views whether a pixel darker than its background
            is a shadow on the floor or the person (:mod:`mocap.views.floor`), and set
            the colour threshold from each image's noise; False: each view alone,
            the fixed thresholds of :class:`~mocap.views.silhouette.SilhouetteParams`.
        shadow_verdicts: with ``floor_test``, also call a floor block darker than any
            shadow the single-image test allows a shadow where two other views see its
            floor point darkened alone, away from where the person stands
            (:mod:`mocap.views.floor`, ``SHADOW``). Off: measured in the twenty-sixth
            session, it took long shadows of a dim room's hard light off the tuning
            varieties (sixteen such takes' mean pooled median 117.8 -> 54.1 mm) but
            held out lost the feet of dark trousers on dark floors in dim rooms (the
            mean over the 96 takes 77.9 -> 79.2 mm, 1014 walk's left foot 166 -> 632).
        flat_below: trunk flatness under which the hull's shoulder line does not
            update the facing (fully trusted from ``flat_below + 0.3``).
        head_radius: metres from the hull trunk's axis end (a trunk and a head above
            the torso) within which the head top must lie.
        head_above, head_gap, head_lost_views, head_lost_drop: where fewer than three
            views found the head within ``head_radius`` (or only the hull's top), a
            head three or more views agree on within ``head_above`` metres of the axis
            end, more than ``head_gap`` above the hull's top, with ``head_lost_views``
            views whose silhouette holds nothing as high as ``head_lost_drop`` below
            it, is the head (:func:`mocap.fusion.trunk.head_above_hull`: the hull
            lost its top, a shirt before a wall of its colour), and the trunk lies
            on the line from the hull's centre to it
            (:func:`mocap.fusion.trunk.trunk_to_head`); 0: never.
        head_width: a head top found where the hull's section 10 cm under it is
            narrower than ``head_width`` times the body's ``head_size`` squared (a
            raised hand or forearm the views labelled the head, or a point above the
            hull) is replaced by the nearest to it of the hull's tops of sections
            that wide within ``head_radius`` of where the trunk expects the head,
            where that one is nearer the expectation than the head found
            (:func:`mocap.fusion.trunk.head_section`,
            :func:`mocap.fusion.trunk.wide_head`); 0 (the default): never. Measured
            at 0.25 and not kept: it took the head off where a shirt and skin of the
            wall's colour had cut it out of the hull (docs/design.md, section 6).
        velocity_damping: the priors of the next frame are the positions moved by
            this share of their last step (constant velocity, damped).
        foot_search_below: height (m) under which a view that lost a foot's label
            offers its unlabelled contour maxima as foot candidates.
        hands_side_slope: the hands' left/right cue fades with how far apart they are
            front to back, or how far in front of the chest a hand found alone is
            (``side_slope`` of :func:`mocap.fusion.consensus.consensus_pair`): in front of the
            body a hand crosses the midline as readily as not (a kick's arms swing
            across). Measured on kick's left hand, p95: 0 -> 349 mm, 0.3-0.4 -> 140,
            0.5-0.6 -> 60, 0.7-1.0 -> 352 (a swap chain elsewhere); the other six
            studio takes the same for all.
        hands_crossed: a hand the contours gave alone, and the other from its skin
            blobs, change labels when swapped they lie this much nearer (metres, summed)
            where each just was (:func:`mocap.fusion.hands.crossed`). Measured on the demo's
            program: left hand p95 346 mm -> 89 (0.3-0.6) or 68 (0.1); the seven studio
            takes unchanged from 0.3 up.
        toe_facing_frames: for this many frames from the start of a track (or from
            when nobody was in view long enough to forget the facing) the facing is
            taken from the way the feet point in the hull near the floor, once a shoe
            shows it (:func:`mocap.fusion.legs.toe_facing`); before, and where none
            does, the person is taken to face the side cameras' mean position (the
            paper's arc), which a rig all around them does not give. 0: never.
        facing_flip_frames, facing_flip_angle: after that, where the feet have pointed
            more than ``facing_flip_angle`` degrees off the facing for
            ``facing_flip_frames`` frames running (frames where no shoe shows it not
            counted, a frame within a right angle clearing the count), the facing is
            turned to the feet's and the track starts again: a trunk tracked half
            round never comes back by continuity alone. 0: never. The feet are asked
            every ``facing_check_every`` frames (2-5 ms of the hull each time).
            Chosen on studio varieties 1-16 (kick, 4 s; never on 1000 and up): the
            mean of the takes' pooled medians 119 -> 112 mm (every frame), 106.4 ->
            105.7 (every second frame); the own look within 3 mm. Twenty-first
            session: a kick's turn or a dance's spin hands the hull's sign-free
            shoulder line the wrong sign for 5-24 frames, and the feet, right in 37
            of the 39 such frames of the tuning kicks where they answered, took 6
            frames to turn it back. Now asked every frame, and 2 answers running of
            the strict hull's shoes (:data:`mocap.engine.facing.STRICT`) turn it:
            with the shoes' new shape limits (:func:`mocap.fusion.legs.toe_facing`)
            the mean of the pooled medians of varieties 1-16's kicks 84.8 -> 68.7
            mm, of 17-32's 61.4 -> 60.3, of 1-12's dance_a and walk 84.3 -> 76.4.
            Steps on the way (1-16's kicks; 1-12's dance_a and walk): 3 answers of
            the looser hull every frame 81.0; 84.1, 2 of them 81.6; 85.2 (a walk
            turned round by two wrong answers); the shoes' shapes alone 72.1; 77.3;
            they and 3 answers of the looser hull 70.7; 77.3; they and 3 of the
            strict hull's 69.2; 77.6.
        facing_track: the facing filtered over the track
            (:class:`mocap.engine.facing.FacingTrack`: a belief over directions and
            turning rates, the shoulder line weighing in up to its sign and by its
            trust, the strict hull's shoes signed in every frame they speak) instead
            of the shoulder line blended into the last facing with the sign nearer it;
            the feet's turn-back above still holds. A dance's spin and a kick's turn
            run 25-45 degrees a frame, and a blend that lags past a right angle takes
            the other sign. Chosen on tuning takes (never 1000 and up): replayed
            offline on the cues the engine logged (45 takes, 8 s and 4 s, 4920
            frames), the frames turned 90 degrees or more 283 -> 248; with the engine
            (4 s, the mean of the takes' pooled medians) 84.9 -> 76.5 mm (35-118,
            kick and walk), 122.8 -> 119.0 (55-324), 181.0 -> 179.5 (257-938), 42.3
            -> 40.9 (1-6, kick and dance_a), 55.1 -> 55.6 (7-16, kick), 38.2 -> 38.2
            (1-8, punch).
        facing_widths: the hull's shoulder line is the mean of its widest direction
            and the line of the side views' widths
            (:func:`mocap.fusion.hull.widths_axis`): a raised leg or a punching arm
            in the trunk's sphere turns the hull's own axis. With ``facing_track``,
            on the same tuning sets: 75.7, 108.0, 177.3, 41.8, 54.1 and 36.2 mm.
        facing_chest, facing_upright: where the trunk's axis is within
            ``facing_upright`` (a cosine) of the vertical and last frame's elbows and
            hands all lie below the chest (``facing_chest``'s first figure), the
            shoulder line is the widths' line of the chest's slices alone, from
            ``facing_chest`` (low, high) shoulder heights over the trunk's centre
            (:func:`mocap.fusion.trunk.chest_clear`); None: never. A walk's swinging
            forearms lie in the whole upper trunk's slices and turn both lines with
            the arms' swing (on a tuning walk 14 degrees one way and 9 the other,
            while the truth's shoulders turned 1-14 degrees the other way). On the
            hull lines logged over 37 tuning takes, the chest's line alone was off
            the truth's by 3.5 / 8.9 degrees (median / p90) in the walks' frames
            against 6.4 / 13.7, and no better in the kicks' and dances' (a lean;
            the punches' arms lie in the chest): hence the two gates. With the
            engine (the mean of the takes' pooled medians): walk 1-12 (8 s) 34.6 ->
            32.7 mm, 35-118 70.4 -> 70.3, 55-324 100.0 -> 99.1, 257-938 169.2 ->
            168.8, 1-6 38.4 -> 38.2, 7-16 52.3 -> 52.3, punch 1-8 33.4 -> 33.4.
        identity_frames, identity_margin: a pair's labels (hands, feet) are swapped
            back when they have contradicted the body for ``identity_frames`` frames
            running (each out of its own root's reach and within the other's), or
            twice as many with each across the midline by ``identity_margin`` m
            (the feet: ``identity_margin_feet``, a walk's feet lie only 0.1 m either
            side; :func:`mocap.fusion.identity.labels_contradicted`); 0 frames: never.
        identity_wide_feet, identity_wide_frames: the feet's labels are swapped back,
            too, once their frames with each foot ``identity_wide_feet`` m or more on
            the other's side of the midline outnumber, since the last swap, those with
            each so on its own side by ``identity_wide_frames``
            (:class:`mocap.fusion.identity.IdentityCheck`'s ``wide``; None: not
            counted): a dance's crossing steps break any run of frames.
        feet_pairing: keyword arguments of :func:`mocap.fusion.consensus.consensus_pair` for
            the feet (the views' 2D labels count for nothing: they swap as legs cross
            in a view; left/right across the facing a little; continuity more than for
            the hands: a foot 0.5 m from its prior loses a view's worth, where crossed
            legs lend one foot's view to the other).
        coast_feet, coast_hands, coast_reach: a foot (a hand) not found last frame
            is sought where its last step carries it, at most ``coast_reach`` m from
            where it was last seen (:class:`mocap.fusion.identity.Sightings`), instead
            of with no prior, the other foot's continuity deciding (a hand: where it
            was last seen): a foot kicked or swung past the other and lost there for a
            frame or two is sought ahead, where it went. Off by default: held out it
            put the medians nearer and left more takes' feet p95 over 150 mm (a
            punch's step starting from rest: docs/design.md, section 6).
        toe_search_px, toe_max_move: each foot point is moved to the toe tip (the
            landmark; the contour's farthest point lies lower and further back:
            measured 30-40 mm): the shoe's front-most silhouette pixel within
            ``toe_search_px``, moving at most ``toe_max_move`` m, and on the floor the
            front end of the shoe in the hull (:func:`mocap.fusion.legs.toe_tips`).
        toe_floor: metres above the floor (the rig's z = 0) that no toe tip goes below
            (a shoe stands on the floor, never in it); None: not held, as before the
            twenty-eighth session, when 30 % of the toe-tip estimates of the tuning
            takes lay below the floor (docs/design.md, section 6). The knees are
            searched from the tips as found (:func:`mocap.fusion.legs.finish_legs`).
        skin_shoulder_gap: a skin-colour hand candidate nearer than this (m) to either
            shoulder is the elbow end of a forearm, not a hand.

    With the hull trunk, the upper trunk (mid-shoulder) lies along the mean of the
    hull's axis and the direction to the head (a spine that bends). A foot not found
    from the foot labels is looked for among the other contour maxima farther than an
    arm's reach from both shoulders (a foot kicked up fast, which the 2D tracking
    loses), seen by three views or more.
    """

    limb_method: str = "bones"
    ankle_turns: tuple = (-50.0, -30.0, -15.0, 15.0, 35.0)
    ankle_cost: float = 0.1
    knee_shin: bool = True
    knees_from_toes: bool = True
    knee_plateau: float | None = 0.1
    knee_anchor: float = 0.0
    elbow_plateau: float | None = None
    elbow_anchor: float = 0.2
    elbow_view_floor: float | None = 0.2
    elbow_views_below: float = 0.85
    hand_rule_width: float = 1.0
    max_stereo_error: float = 12.0
    lost_after: int = 3
    facing_reset_after: int = 15
    threads: int = 2
    processes: int = 1
    round_below: float = 1.25
    min_hand_views: int = 3
    pair_radius: float = 0.15
    skin_trust: float = 0.6
    skin_explain: float = 0.1
    elbow_margin: float = 0.05
    trunk: str = "hull"
    trunk_radius: float = 1.35
    hull_miss_share: float = 0.15
    hull_retry_share: float = 0.3
    floor_test: bool = True
    shadow_verdicts: bool = False
    trunk_from_head: float = 0.2
    trunk_slack: float = 0.0
    trunk_elongation: float = 1.4
    flat_below: float = 1.1
    velocity_damping: float = 0.7
    foot_search_below: float = 0.35
    skin_shoulder_gap: float = 0.38
    toe_search_px: float = 10.0
    toe_max_move: float = 0.08
    toe_floor: float | None = 0.0
    head_radius: float = 0.3
    head_above: float = 0.7
    head_gap: float = 0.15
    head_lost_views: int = 2
    head_lost_drop: float = 0.25
    head_width: float = 0.0
    hands_side_slope: float = 0.5
    hands_crossed: float = 0.3
    toe_facing_frames: int = 15
    facing_flip_frames: int = 2
    facing_flip_angle: float = 120.0
    facing_check_every: int = 1
    facing_track: bool = True
    facing_widths: bool = True
    facing_chest: tuple | None = (0.35, 1.2)
    facing_upright: float = 0.97
    identity_frames: int = 4
    identity_margin: float = 0.15
    identity_margin_feet: float = 0.05
    identity_wide_feet: float | None = 0.2
    identity_wide_frames: int = 3
    coast_feet: bool = False
    coast_hands: bool = False
    coast_reach: float = 0.3
    feet_pairing: dict = field(default_factory=lambda: {
        "label_bonus": 0.0, "side_bonus": 0.2, "side_scale": 0.1, "prior_weight": 1.0})

    def __post_init__(self) -> None:
        for name, allowed in (("trunk", TRUNK_METHODS), ("limb_method", LIMB_METHODS)):
            value = getattr(self, name)
            if value not in allowed:
                raise InputError(f"EngineParams: field '{name}': expected one of "
                                 f"{allowed}, got {value!r}")
        floor = self.elbow_view_floor
        if floor is not None and not (isinstance(floor, int | float) and 0.0 < floor <= 1.0):
            raise InputError(f"EngineParams: field 'elbow_view_floor': expected None or a "
                             f"share in (0, 1], got {floor!r}")
        below = self.elbow_views_below
        if not (isinstance(below, int | float) and 0.0 < below <= 1.0):
            raise InputError(f"EngineParams: field 'elbow_views_below': expected a share "
                             f"in (0, 1], got {below!r}")
        toe = self.toe_floor
        if toe is not None and not _real(toe):
            raise InputError(f"EngineParams: field 'toe_floor': expected None or metres "
                             f"above the floor, got {toe!r}")
        el = self.trunk_elongation
        if not (_real(el) and el >= 0):
            raise InputError(f"EngineParams: field 'trunk_elongation': expected a ratio "
                             f">= 0 (0: off), got {el!r}")
        if self.processes not in (1, 2):
            raise InputError(f"EngineParams: field 'processes': expected 1 or 2, "
                             f"got {self.processes!r}")
        if not (isinstance(self.facing_check_every, int) and self.facing_check_every >= 1):
            raise InputError(f"EngineParams: field 'facing_check_every': expected a whole "
                             f"number of frames >= 1, got {self.facing_check_every!r}")


def _real(x) -> bool:
    """A finite int or float, not a bool."""
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)
