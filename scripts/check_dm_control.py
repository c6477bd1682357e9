"""Load an exported multi-UAV scene in dm_control and step it, failing on any warning.

dm_control is not a dependency of the package, and no dm_control release runs on the mujoco the package
pins (dm_control 1.0.52, the one that accepts mujoco 4.0.1, fails on any model there: its indexer asks
MjModel for ``flex_solmix``). So the check runs in its own environment with the exported files only:

    python -m uav_mujoco.export --permutation perm6 --uavs 4 --seed 3 --out outputs/swarm_scene/
    python -m venv /tmp/dmc && /tmp/dmc/bin/pip install mujoco==4.1.0 dm_control==1.0.53
    MUJOCO_GL=egl /tmp/dmc/bin/python scripts/check_dm_control.py outputs/swarm_scene/scene.xml --uavs 4

It parses the file with PyMJCF (``mjcf.from_path``), builds ``mjcf.Physics`` and ``mujoco.Physics`` from
it, steps each 100 times, and checks that no Python warning and no MuJoCo warning counter was raised and
that UAV i's three velocity actuators carry its index (UAV 0: uav_vx/vy/vz; UAV i: uav_i_vx/vy/vz).
Exit status 0 when all holds; the failures are printed otherwise.
"""

from __future__ import annotations

import argparse
import sys
import warnings


def expected_actuators(n_uavs: int) -> list[str]:
    prefixes = ["uav"] + [f"uav_{i}" for i in range(1, n_uavs)]
    return [f"{prefix}_v{axis}" for prefix in prefixes for axis in "xyz"]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("xml", help="an exported scene.xml (python -m uav_mujoco.export ... --uavs N)")
    parser.add_argument("--uavs", type=int, required=True, help="the UAV count it was exported with")
    parser.add_argument("--steps", type=int, default=100, help="physics steps per loader (default: 100)")
    args = parser.parse_args(argv)
    if args.uavs < 1:
        parser.error(f"--uavs {args.uavs} is invalid: must be at least 1")

    from dm_control import mjcf  # imported here: the package's own environment does not have it
    from dm_control import mujoco as dm_mujoco

    problems: list[str] = []
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        root = mjcf.from_path(args.xml)
        loaded = {
            "mjcf.Physics": mjcf.Physics.from_mjcf_model(root),
            "mujoco.Physics": dm_mujoco.Physics.from_xml_path(args.xml),
        }
        for name, physics in loaded.items():
            for _ in range(args.steps):
                physics.step()
            raised = [int(w.number) for w in physics.data.warning]
            if any(raised):
                problems.append(f"{name}: MuJoCo warning counters {raised} after {args.steps} steps")
    # with no display glfw may warn (GLFWError); MUJOCO_GL=egl renders without one, so that one is not a finding
    problems += [
        f"Python warning: {w.category.__name__}: {w.message}" for w in caught if "GLFW" not in w.category.__name__
    ]

    actuators = [a.name for a in root.find_all("actuator")]
    want = expected_actuators(args.uavs)
    if actuators[: len(want)] != want:
        problems.append(f"actuators {actuators} do not start with the expected {want}")
    for name, physics in loaded.items():
        if physics.model.nu != len(want):
            problems.append(f"{name}: {physics.model.nu} actuators, expected {len(want)}")

    if problems:
        print("\n".join(problems))
        return 1
    print(
        f"{args.xml}: {args.uavs} UAVs, {len(actuators)} actuators ({', '.join(want[:3])} ... {want[-1]}), "
        f"{args.steps} steps in mjcf.Physics and mujoco.Physics, no warnings"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
