"""The static scene: a grass pitch and a goal with a net, and where the ball is.

The goal is centred on x = 0 with its goal line at ``goal.line_y`` (+Y from the
studio). Posts and crossbar are cylinders; the net is a box of thick slabs just
outside its surfaces (back, roof and both sides), made dead (low restitution, high
friction) so it stops the ball instead of bouncing it out. The pitch is an infinite
plane at z = 0; its lines are drawn by the renderer from :class:`GoalGeometry`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from physics.bullet import pb
from physics.config import GoalConfig, PhysicsConfig


@dataclass(frozen=True)
class GoalGeometry:
    """Where the goal is, metres, world frame (posts centred on the goal line).

    Attributes:
        line_y: y of the goal line's centre (the line is ``2 * post_radius`` wide).
        half_width: x of each post's inner edge (7.32 / 2).
        height: z of the crossbar's lower edge.
        post_radius: radius of posts and crossbar.
        depth: how far the net's back is behind the goal line.
    """

    line_y: float
    half_width: float
    height: float
    post_radius: float
    depth: float

    @classmethod
    def from_config(cls, goal: GoalConfig) -> GoalGeometry:
        return cls(goal.line_y, goal.width / 2.0, goal.height, goal.post_radius, goal.net_depth)

    @property
    def post_x(self) -> float:
        """|x| of the post centres."""
        return self.half_width + self.post_radius

    @property
    def bar_z(self) -> float:
        """z of the crossbar's centre."""
        return self.height + self.post_radius

    def posts(self) -> list[tuple[np.ndarray, np.ndarray]]:
        """Posts and crossbar as (end, end) pairs of their centre lines, (3,) metres."""
        y, x, z = self.line_y, self.post_x, self.bar_z
        return [
            (np.array([-x, y, 0.0]), np.array([-x, y, z])),
            (np.array([x, y, 0.0]), np.array([x, y, z])),
            (np.array([-x, y, z]), np.array([x, y, z])),
        ]


def ball_in_goal(position: np.ndarray, goal: GoalGeometry, ball_radius: float) -> bool:
    """The whole ball is over the goal line, between the posts and under the bar."""
    x, y, z = (float(v) for v in position)
    return (
        y > goal.line_y + goal.post_radius + ball_radius
        and abs(x) < goal.half_width
        and z < goal.height
        and y < goal.line_y + goal.depth + goal.post_radius
    )


def out_of_play(position: np.ndarray, cfg: PhysicsConfig) -> str | None:
    """Which line the whole ball has crossed (``"touchline"``, ``"goal_line"``,
    ``"halfway_line"``), or None. A ball in the goal is not out: test that first."""
    x, y, _ = (float(v) for v in position)
    r = cfg.ball.radius
    if abs(x) > cfg.pitch.touchline_x + r:
        return "touchline"
    if y > cfg.goal.line_y + cfg.goal.post_radius + r:
        return "goal_line"
    if y < cfg.pitch.halfway_y - r:
        return "halfway_line"
    return None


def _static(client, shape, position, orientation=(0.0, 0.0, 0.0, 1.0)) -> int:
    return pb.createMultiBody(
        baseMass=0.0, baseCollisionShapeIndex=shape, basePosition=list(position),
        baseOrientation=list(orientation), useMaximalCoordinates=True, physicsClientId=client,
    )


def _dynamics(client, body, restitution, friction, rolling=0.0) -> None:
    pb.changeDynamics(
        body, -1, restitution=restitution, lateralFriction=friction,
        rollingFriction=rolling, physicsClientId=client,
    )


def build_static(client: int, cfg: PhysicsConfig, group: int, mask: int) -> dict[str, list[int]]:
    """Create the ground, posts, crossbar and net in ``client``.

    Returns:
        body ids by part: ``{"ground": [...], "posts": [...], "net": [...]}``.
    """
    g = GoalGeometry.from_config(cfg.goal)
    ground = _static(client, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=client),
                     (0, 0, 0))
    _dynamics(client, ground, cfg.pitch.restitution, cfg.pitch.friction)
    parts: dict[str, list[int]] = {"ground": [ground], "posts": [], "net": []}

    r = g.post_radius
    up = g.bar_z + r  # top of the crossbar
    post = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=up, physicsClientId=client)
    for sx in (-1.0, 1.0):
        parts["posts"].append(_static(client, post, (sx * g.post_x, g.line_y, up / 2)))
    bar_len = 2 * g.post_x
    bar = pb.createCollisionShape(pb.GEOM_CYLINDER, radius=r, height=bar_len,
                                  physicsClientId=client)
    along_x = pb.getQuaternionFromEuler([0.0, np.pi / 2, 0.0])
    parts["posts"].append(_static(client, bar, (0.0, g.line_y, g.bar_z), along_x))
    for b in parts["posts"]:
        _dynamics(client, b, cfg.goal.post_restitution, 0.5)

    # Net slabs: half extents and centres. The roof and sides start one post radius
    # behind the line so a ball meeting a post from the front meets the round post.
    t = cfg.goal.net_thickness / 2
    y0, y1 = g.line_y + r, g.line_y + g.depth
    ym, yh = (y0 + y1) / 2, (y1 - y0) / 2
    slabs = [
        ((g.post_x + t, t, g.bar_z / 2 + t), (0.0, y1 + t, g.bar_z / 2)),  # back
        ((g.post_x, yh, t), (0.0, ym, g.bar_z + t)),  # roof
        ((t, yh, g.bar_z / 2), (-(g.post_x + t), ym, g.bar_z / 2)),  # left side
        ((t, yh, g.bar_z / 2), (g.post_x + t, ym, g.bar_z / 2)),  # right side
    ]
    for half, centre in slabs:
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=list(half), physicsClientId=client)
        parts["net"].append(_static(client, shape, centre))
    for b in parts["net"]:
        _dynamics(client, b, cfg.goal.net_restitution, cfg.goal.net_friction)

    for ids in parts.values():
        for b in ids:
            pb.setCollisionFilterGroupMask(b, -1, group, mask, physicsClientId=client)
    return parts
