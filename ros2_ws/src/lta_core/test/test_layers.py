"""The layers of the packages, read from every import in the tree (function-level ones too).

    lta_core (pure)  <  lta_core.ros (the ROS edge)  <  lta_sim (MuJoCo)  <  lta_estimator, lta_bgs
    <  lta_policies  <  lta_bringup

No package imports one above it, and no pure core imports rclpy, MuJoCo or the message packages.
"""

import ast
from pathlib import Path

SRC = Path(__file__).resolve().parents[2]
RANK = {"lta_core": 0, "lta_core.ros": 1, "lta_sim": 2, "lta_estimator": 3, "lta_bgs": 3, "lta_policies": 4,
        "lta_bringup": 5}
ROS_OR_SIM = ("rclpy", "mujoco", "lta_msgs", "geometry_msgs", "sensor_msgs", "std_msgs", "rosgraph_msgs",
              "std_srvs", "builtin_interfaces", "lta_sim")
# The pure cores: every module but the nodes, the simulator-driven benchmarks, plots, the training
# envs and the terrain curriculum (which lays its bands on lta_sim's terrain field).
PURE_CORES = ["lta_core/*.py", "lta_estimator/{contact,estimator,kinematics,noise,orientation,velocity_kf}.py",
              "lta_bgs/{gaits,scheduler,transitions,footholds,validation}.py",
              "lta_policies/{metrics,rewards,observation,commands,stand_hold,symmetry,gait_rewards}.py"]


def layer(module: str) -> str | None:
    if module.startswith("lta_core.ros"):
        return "lta_core.ros"
    top = module.split(".")[0]
    return top if top in RANK else None


def imports(path: Path) -> list[str]:
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            found += [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            found += [node.module] + [f"{node.module}.{a.name}" for a in node.names]
    return found


def modules():
    for path in sorted(SRC.glob("lta_*/lta_*/**/*.py")):
        package_dir = path.relative_to(SRC).parts[1]
        name = ".".join(path.relative_to(SRC / path.relative_to(SRC).parts[0]).with_suffix("").parts)
        yield path, name, package_dir


def expand(pattern: str) -> list[str]:
    head, _, tail = pattern.partition("{")
    if not tail:
        return [pattern]
    names, rest = tail.split("}")
    return [head + n + rest for n in names.split(",")]


def test_no_package_imports_one_above_it():
    upward = []
    for path, name, _ in modules():
        own = layer(name)
        for imported in imports(path):
            other = layer(imported)
            if other is not None and RANK[other] > RANK[own]:
                upward.append(f"{name} ({own}) imports {imported} ({other})")
    assert not upward, "\n".join(sorted(set(upward)))


def test_the_pure_cores_import_no_ros_and_no_simulator():
    cores = {p for pattern in PURE_CORES for e in expand(pattern) for p in SRC.glob(f"*/{e}")}
    assert len(cores) > 25
    impure = [f"{p.relative_to(SRC)} imports {m}" for p in sorted(cores) for m in imports(p)
              if m.split(".")[0] in ROS_OR_SIM]
    assert not impure, "\n".join(impure)
