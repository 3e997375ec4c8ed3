"""The Unitree A1 as a MuJoCo model, built in code from the URDF in the pybullet wheel.

``build_model`` loads ``pybullet_data/a1/a1.urdf`` with ``mujoco.MjSpec`` and adds what the
URDF lacks: a free joint on the trunk, the paper's joint PD as position actuators, an IMU,
foot sites with contact-force sensors, foot friction, the terrain and the physics options.
``ModelIndex`` says where each quantity lives in qpos, qvel and sensordata.

The PD law (paper, Methods, Control Framework Overview) tau = Kp (q* - q) - Kd q_dot is a
MuJoCo position actuator per joint: force = gainprm[0] ctrl + biasprm[1] q + biasprm[2] q_dot
with gainprm[0] = Kp, biasprm = (0, -Kp, -Kd), ctrl = q*; MuJoCo applies it every physics step
and clips it to forcerange = the URDF's effort limits. ``set_pd_gains`` rewrites those
parameters, so gains are a property of a model: a batch gives each robot its own model copy.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass

import mujoco
import numpy as np
import pybullet_data

from lta_core import constants as C
from lta_sim.terrain import Terrain

A1_URDF = os.path.join(pybullet_data.getDataPath(), "a1", "a1.urdf")

# Which robot geoms touch the terrain. The robot never collides with itself in the first two.
#   feet_trunk: the four toe spheres and the trunk box (the default; measured with
#               ``python -m lta_sim.benchmark --contacts ...``: about 15 % faster than legs,
#               25 % faster than all);
#   legs:       those plus the thigh and calf boxes;
#   all:        every URDF collision geom, with each other and the terrain (MuJoCo's default).
CONTACT_SETS = ("feet_trunk", "legs", "all")

# Supplementary Table 4: mu_fric = clip(0.6 + 0.5 N(0, 1), 0.4, 1); 0.6 is its centre.
FOOT_FRICTION = 0.6
FOOT_SITE_MARGIN = 0.005    # touch site radius beyond the foot sphere, to hold the contact point
TRUNK_SITE_MARGIN = 0.005   # touch site half-size beyond the trunk box, likewise
# MuJoCo's friction constraints are soft: at the default impratio 1 a foot under a steady
# sideways load creeps, and the A1 in its nominal pose slides down and sits within ~2 s even at
# friction 1. impratio 100 (as in MuJoCo Menagerie's A1) makes static friction hold; measured
# cost about 20 % of physics throughput. The pyramidal cone (MuJoCo's default) is kept: the
# elliptic one cost about the same here, but with it the nominal pose slides and falls at
# friction 0.6. MuJoCo's default Newton solver (up to 100 iterations) needs about 2.4 here;
# capping it at 4 or 10 bought no speed.
CONE = mujoco.mjtCone.mjCONE_PYRAMIDAL
IMPRATIO = 100.0

_ROBOT_BIT, _TERRAIN_BIT = 1, 2


@dataclass(frozen=True)
class ModelIndex:
    """Addresses in a compiled model, each array in ``constants`` order (legs FL, FR, RL, RR;
    joints hip, thigh, calf)."""

    joint_qpos: np.ndarray      # (12,) qpos addresses of the joints
    joint_qvel: np.ndarray      # (12,) qvel addresses of the joints
    gyro: slice                 # sensordata slices:
    accelerometer: slice
    tau: slice                  # 12 actuator forces, after clipping
    trunk_force: slice          # 1 touch sensor: the trunk on the terrain
    foot_force: slice           # 4 touch sensors
    foot_position: slice        # 4 x 3 world frame
    foot_velocity: slice        # 4 x 3 world frame


def load_a1_spec(render: bool = False) -> mujoco.MjSpec:
    """The A1 URDF as an MjSpec; with ``render`` its visual meshes are kept too."""
    if not render:
        return mujoco.MjSpec.from_file(A1_URDF)
    # MuJoCo's URDF parser drops visuals unless told otherwise inside the URDF itself.
    mesh_dir = os.path.dirname(A1_URDF)
    with open(A1_URDF, encoding="utf-8") as f:
        urdf = f.read()
    compiler = f'<mujoco><compiler discardvisual="false" meshdir="{mesh_dir}"/></mujoco>'
    return mujoco.MjSpec.from_string(re.sub(r"(<robot[^>]*>)", r"\1" + compiler, urdf, count=1))


def build_model(
    terrain: Terrain,
    *,
    physics_dt: float = C.PHYSICS_DT,
    contacts: str = "feet_trunk",
    render: bool = False,
) -> mujoco.MjModel:
    """Compile the A1 on ``terrain``; PD gains constants.KP / constants.KD."""
    if contacts not in CONTACT_SETS:
        raise ValueError(f"unknown contact set {contacts!r}; valid: {', '.join(CONTACT_SETS)}")
    spec = load_a1_spec(render)
    spec.modelname = "a1"
    spec.option.timestep = physics_dt
    # Semi-implicit Euler: stable for the PD at 2 ms (the calf, the lightest link, has
    # dt Kd / I = 0.5 at DAMPING_KD; 2 is the limit), cheaper than implicitfast, and it lets
    # the backend recover the solver warmstart exactly (see backend.py).
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.cone = CONE
    spec.option.impratio = IMPRATIO

    spec.body(C.URDF_BASE_LINK).add_freejoint(name="base")
    _set_collisions(spec, contacts)
    _add_sites_and_sensors(spec)
    _add_actuators(spec)
    terrain.add_to_spec(spec, contype=_TERRAIN_BIT, conaffinity=_ROBOT_BIT)
    if render:
        spec.worldbody.add_light(pos=[0, 0, 3], dir=[0, 0, -1],
                                 type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    try:
        return spec.compile()
    except ValueError as e:
        if render:
            raise ValueError(f"A1 visual meshes did not load from {os.path.dirname(A1_URDF)}/"
                             f"meshes: {e}") from e
        raise


def _set_collisions(spec: mujoco.MjSpec, contacts: str) -> None:
    # The URDF parser marks collision geoms contype = conaffinity = 1 and visuals 0 / 0.
    collision = [g for g in spec.geoms if g.contype or g.conaffinity]
    for g in collision:
        body = g.parent.name
        is_foot = body in C.URDF_FOOT_LINKS
        if is_foot:
            g.friction = [FOOT_FRICTION, 0.005, 0.0001]
            g.priority = 1      # the foot's friction wins over the terrain's, see terrain.py
        if contacts == "all" and body != "imu_link":
            g.contype, g.conaffinity = _ROBOT_BIT, _ROBOT_BIT | _TERRAIN_BIT
            continue
        selected = is_foot or body == C.URDF_BASE_LINK
        if contacts == "legs":
            selected |= body.endswith(("_upper", "_lower"))
        # A robot geom with conaffinity 0 touches the terrain (affinity _ROBOT_BIT) only.
        g.contype, g.conaffinity = (_ROBOT_BIT, 0) if selected else (0, 0)


def _add_sites_and_sensors(spec: mujoco.MjSpec) -> None:
    imu = spec.body("imu_link").add_site(name="imu")
    spec.add_sensor(name="gyro", type=mujoco.mjtSensor.mjSENS_GYRO,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=imu.name)
    spec.add_sensor(name="accelerometer", type=mujoco.mjtSensor.mjSENS_ACCELEROMETER,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname=imu.name)
    for name in C.JOINT_NAMES:
        spec.add_sensor(name=f"{name}_tau", type=mujoco.mjtSensor.mjSENS_ACTUATORFRC,
                        objtype=mujoco.mjtObj.mjOBJ_ACTUATOR, objname=name)
    sites = []
    for leg, link in zip(C.LEG_NAMES, C.URDF_FOOT_LINKS):
        site = spec.body(link).add_site(name=f"{leg}_foot", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                                        size=[C.FOOT_RADIUS + FOOT_SITE_MARGIN, 0, 0],
                                        rgba=[0, 0, 0, 0])
        sites.append(site.name)
    # The trunk's collision box, a little larger: its touch sensor tells a fall onto a bump.
    trunk = spec.body(C.URDF_BASE_LINK)
    box = next(g for g in trunk.geoms if g.contype or g.conaffinity)
    trunk.add_site(name="trunk", type=mujoco.mjtGeom.mjGEOM_BOX, pos=box.pos,
                   size=np.asarray(box.size) + TRUNK_SITE_MARGIN, rgba=[0, 0, 0, 0])
    spec.add_sensor(name="trunk_force", type=mujoco.mjtSensor.mjSENS_TOUCH,
                    objtype=mujoco.mjtObj.mjOBJ_SITE, objname="trunk")
    for kind, sensor in (("force", mujoco.mjtSensor.mjSENS_TOUCH),
                         ("pos", mujoco.mjtSensor.mjSENS_FRAMEPOS),
                         ("vel", mujoco.mjtSensor.mjSENS_FRAMELINVEL)):
        for site in sites:
            spec.add_sensor(name=f"{site}_{kind}", type=sensor,
                            objtype=mujoco.mjtObj.mjOBJ_SITE, objname=site)


def _add_actuators(spec: mujoco.MjSpec) -> None:
    for name, urdf_name, limit in zip(C.JOINT_NAMES, C.URDF_JOINT_NAMES, C.TORQUE_LIMIT):
        act = spec.add_actuator(name=name, target=urdf_name, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        act.set_to_position(kp=C.KP, kv=C.KD)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = [-limit, limit]
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_FALSE


def set_pd_gains(model: mujoco.MjModel, kp: np.ndarray | float, kd: np.ndarray | float) -> None:
    """Set the PD gains of ``model``'s 12 actuators; scalars or (12,) arrays [N m/rad, N m s/rad].

    Kp = 0 with Kd > 0 is the bridge's damping mode."""
    kp = np.broadcast_to(np.asarray(kp, dtype=float), (C.NUM_JOINTS,))
    kd = np.broadcast_to(np.asarray(kd, dtype=float), (C.NUM_JOINTS,))
    model.actuator_gainprm[:, 0] = kp
    model.actuator_biasprm[:, 1] = -kp
    model.actuator_biasprm[:, 2] = -kd


def model_index(model: mujoco.MjModel) -> ModelIndex:
    """Look up the addresses ``build_model`` created, by name."""
    joints = [model.joint(n) for n in C.URDF_JOINT_NAMES]
    # The backend reads the base pose and twist at qpos[0:7] and qvel[0:6].
    assert model.joint("base").qposadr[0] == 0 and model.joint("base").dofadr[0] == 0

    def span(first: str, count: int) -> slice:
        # build_model adds each group's sensors one after another.
        i = model.sensor(first).id
        return slice(model.sensor_adr[i], model.sensor_adr[i + count - 1]
                     + model.sensor_dim[i + count - 1])

    first_leg = C.LEG_NAMES[0]
    return ModelIndex(
        joint_qpos=np.array([j.qposadr[0] for j in joints]),
        joint_qvel=np.array([j.dofadr[0] for j in joints]),
        gyro=span("gyro", 1),
        accelerometer=span("accelerometer", 1),
        tau=span(f"{C.JOINT_NAMES[0]}_tau", C.NUM_JOINTS),
        trunk_force=span("trunk_force", 1),
        foot_force=span(f"{first_leg}_foot_force", C.NUM_LEGS),
        foot_position=span(f"{first_leg}_foot_pos", C.NUM_LEGS),
        foot_velocity=span(f"{first_leg}_foot_vel", C.NUM_LEGS),
    )
