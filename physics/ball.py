"""The ball: a size-5 football body, and the air forces on it (pure).

Air drag and Magnus lift are applied as a velocity change before every physics step
(``resetBaseVelocity``), not with ``applyExternalForce``: in this pybullet build any
external force on a body that is about to touch the ground changes its bounce (a 0.2 N
push made a 2 m drop rebound 30 % lower), which a force this small must not do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from physics.bullet import pb
from physics.config import BallConfig


@dataclass(frozen=True)
class BallState:
    """The ball at one instant.

    Attributes:
        position: (3,) float64 centre, metres, world frame.
        orientation: (4,) float64 quaternion x, y, z, w (ball frame -> world).
        velocity: (3,) float64 m/s. spin: (3,) float64 angular velocity, rad/s.
    """

    position: np.ndarray
    orientation: np.ndarray
    velocity: np.ndarray
    spin: np.ndarray

    @cached_property  # read many times a step by the hooks (the state never changes)
    def speed(self) -> float:
        """|velocity|, m/s."""
        v = self.velocity
        return math.sqrt(float(v[0]) ** 2 + float(v[1]) ** 2 + float(v[2]) ** 2)


def air_velocity_change(velocity: np.ndarray, spin: np.ndarray, cfg: BallConfig, dt: float,
                        lift: bool = True) -> np.ndarray:
    """Velocity change from air over one step.

    Drag ``F = 0.5 rho Cd A |v| v`` against the motion; Magnus lift ``F = 0.5 rho A C_L
    |v|^2`` along ``spin x v`` with ``C_L = min(lift_slope * r |w| / |v|, max_lift)``
    (set ``lift=False`` on the ground, where the free-stream model does not hold).

    Args:
        velocity: (3,) m/s. spin: (3,) rad/s. dt: seconds.

    Returns:
        (3,) m/s to add to the velocity.
    """
    v = np.asarray(velocity, dtype=np.float64).tolist()
    return np.array(air_dv(v, np.asarray(spin, dtype=np.float64).tolist(), cfg, dt, lift))


def air_dv(velocity, spin, cfg: BallConfig, dt: float, lift: bool = True) -> list[float]:
    """:func:`air_velocity_change` as a list of three floats, from (3,) lists of floats
    (the world's loop calls it every step the ball moves)."""
    vx, vy, vz = velocity
    speed = math.sqrt(vx * vx + vy * vy + vz * vz)
    if speed < 1e-9:
        return [0.0, 0.0, 0.0]
    q = 0.5 * cfg.air_density * cfg.area / cfg.mass  # (m/s^2) per (m/s)^2 per coefficient
    k = -q * cfg.drag_coefficient * speed * dt
    dv = [k * vx, k * vy, k * vz]
    if lift and cfg.lift_slope > 0:
        wx, wy, wz = spin
        cx, cy, cz = wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx  # spin x v
        n = math.sqrt(cx * cx + cy * cy + cz * cz)
        if n > 1e-9:
            w = math.sqrt(wx * wx + wy * wy + wz * wz)
            cl = min(cfg.lift_slope * cfg.radius * w / speed, cfg.max_lift)
            f = q * cl * speed * speed * dt / n
            dv = [dv[0] + f * cx, dv[1] + f * cy, dv[2] + f * cz]
    return dv


def create_ball(client: int, cfg: BallConfig, position, group: int, mask: int) -> int:
    """Create the ball body at ``position`` (3,) metres; returns its id."""
    shape = pb.createCollisionShape(pb.GEOM_SPHERE, radius=cfg.radius, physicsClientId=client)
    bid = pb.createMultiBody(
        baseMass=cfg.mass, baseCollisionShapeIndex=shape, basePosition=list(position),
        useMaximalCoordinates=True, physicsClientId=client,
    )
    inertia = cfg.inertia
    # mass must be passed with localInertiaDiagonal: without it this pybullet build
    # zeroes a maximal-coordinates body's mass (and the next step is NaN).
    pb.changeDynamics(
        bid, -1, mass=cfg.mass, localInertiaDiagonal=[inertia] * 3,
        restitution=cfg.restitution, lateralFriction=cfg.friction,
        rollingFriction=cfg.rolling_friction, spinningFriction=cfg.spinning_friction,
        linearDamping=0.0, angularDamping=cfg.spin_damping,
        ccdSweptSphereRadius=0.9 * cfg.radius if cfg.ccd else 0.0,
        activationState=pb.ACTIVATION_STATE_DISABLE_SLEEPING, physicsClientId=client,
    )
    pb.setCollisionFilterGroupMask(bid, -1, group, mask, physicsClientId=client)
    return bid


def read_ball(client: int, bid: int) -> BallState:
    pos, orn = pb.getBasePositionAndOrientation(bid, physicsClientId=client)
    vel, spin = pb.getBaseVelocity(bid, physicsClientId=client)
    a = np.array(pos + orn + vel + spin)  # one array, four views (it runs every step)
    # (BallState(...) without the frozen dataclass's __init__, which sets each field
    # through object.__setattr__; the cached speed from the same floats: what
    # BallState.speed computes)
    state = _new(BallState)
    state.__dict__.update(position=a[0:3], orientation=a[3:7], velocity=a[7:10],
                          spin=a[10:13],
                          speed=math.sqrt(vel[0] ** 2 + vel[1] ** 2 + vel[2] ** 2))
    return state


_new = object.__new__
