"""Microseconds per call of the model API beside the raw Pinocchio calls each one wraps, on the
same model, in one run (issue 18, item 5: each within 3x of its raw calls).

    python benchmarks/bench_model.py [--params table2] [--robot tiago] [--repeats 15]

Each row times ``MobileManipulator.<method>`` and the Pinocchio calls it makes, called from
Python with the arguments prepared (Pinocchio's configuration ``qp``, velocity ``S v``). The
machine is shared and noisy: compare the ratios, which come from one run with the calls
interleaved (each repeat times every case once, the median over repeats is shown).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import pinocchio as pin

import mobman_pin as mm

#: The target of issue 18, item 5: the model API within this factor of its raw calls.
TARGET_RATIO = 3.0


def _time(fn, number: int) -> float:
    """CPU time of this thread per call [µs] (a loaded machine disturbs it less than wall)."""
    start = time.thread_time()
    for _ in range(number):
        fn()
    return (time.thread_time() - start) / number * 1e6


def cases(robot: mm.MobileManipulator, rng: np.random.Generator) -> dict:
    """name -> (the model API call, the raw Pinocchio calls it wraps, what the raw calls are)."""
    q, v = robot.random_configuration(rng), rng.normal(size=robot.nv)
    tau, tau_d = rng.normal(size=robot.nv), rng.normal(size=robot.nv)
    qp, qdot = robot.pin_configuration(q), robot.S_full(q) @ v
    model, data, ee = robot.model, robot.data, robot.model.getFrameId(robot.description.ee_frame)
    lwa = pin.LOCAL_WORLD_ALIGNED

    def raw_ee_position():
        pin.forwardKinematics(model, data, qp)
        return pin.updateFramePlacement(model, data, ee).translation.copy()

    def raw_dynamics():
        return pin.crba(model, data, qp), pin.rnea(model, data, qp, qdot, qdot)

    def raw_reduced():
        return (pin.crba(model, data, qp), pin.computeCoriolisMatrix(model, data, qp, qdot),
                pin.computeGeneralizedGravity(model, data, qp))

    return {
        "ee_position": (lambda: robot.ee_position(q), raw_ee_position,
                        "forwardKinematics + updateFramePlacement"),
        "ee_jacobian": (lambda: robot.ee_jacobian(q),
                        lambda: pin.computeFrameJacobian(model, data, qp, ee, lwa),
                        "computeFrameJacobian"),
        "forward_dynamics": (lambda: robot.forward_dynamics(q, v, tau, tau_d), raw_dynamics,
                             "crba + rnea"),
        "reduced_mass_and_bias": (lambda: robot.reduced_mass_and_bias(q, v), raw_dynamics,
                                  "crba + rnea"),
        "reduced_dynamics": (lambda: robot.reduced_dynamics(q, v), raw_reduced,
                             "crba + coriolis + gravity"),
        # S wraps no Pinocchio call: shown beside the cheapest one on the model
        "S": (lambda: robot.S(q), lambda: pin.forwardKinematics(model, data, qp),
              "forwardKinematics (no own call)"),
    }


def compare(robot: mm.MobileManipulator, label: str, *, repeats: int = 41,
            number: int = 300) -> None:
    """Print µs per call of each case and its ratio to the raw calls (medians of ``repeats``
    interleaved blocks of ``number`` calls; CPU time of this thread)."""
    table = cases(robot, np.random.default_rng(0))
    times: dict[str, list[tuple[float, float]]] = {name: [] for name in table}
    for _ in range(repeats):  # interleaved: every case once per repeat, short repeats
        for name, (api, raw, _) in table.items():  # so that a load spike hits both sides
            times[name].append((_time(api, number), _time(raw, number)))
    print(f"robot: {label} (Pinocchio nv = {robot.model.nv}), median of {repeats} x "
          f"{number} calls")
    print(f"{'model API':24s} {'us/call':>8s}   {'raw Pinocchio':40s} {'us/call':>8s} "
          f"{'ratio':>6s}")
    for name, (_, _, what) in table.items():
        api_us = statistics.median(t[0] for t in times[name])
        raw_us = statistics.median(t[1] for t in times[name])
        ratio = statistics.median(t[0] / t[1] for t in times[name])
        flag = "" if ratio <= TARGET_RATIO else f"  > {TARGET_RATIO:g}x"
        print(f"{name:24s} {api_us:8.2f}   {what:40s} {raw_us:8.2f} {ratio:6.2f}{flag}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--params", default="table2", help="parameter set of the paper's robot")
    parser.add_argument("--robot", default=None, help="a registry robot instead (mm.load_robot)")
    parser.add_argument("--repeats", type=int, default=41)
    parser.add_argument("--number", type=int, default=300)
    args = parser.parse_args()
    robot = (mm.load_robot(args.robot) if args.robot
             else mm.MobileManipulator.from_params(args.params))
    compare(robot, args.robot or args.params, repeats=args.repeats, number=args.number)


if __name__ == "__main__":
    main()
