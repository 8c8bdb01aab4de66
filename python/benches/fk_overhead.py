"""Per-call cost of Crane.fk from Python against the same work looped in Rust.

Run: python benches/fk_overhead.py   (after `pip install ./python`)

Prints the best-of-repeats time per call of: the Rust loop (Crane._time_fk: forward
kinematics and the gripper point, no Python), Crane.fk(q) from Python with a float64
array and with a list, and Crane.fk_many(Q) per configuration; the difference between
the first two is the binding's overhead per call.
"""

import timeit

import numpy as np

import craneplan

N = 200_000
REPEATS = 7


def best(stmt, number):
    return min(timeit.repeat(stmt, number=number, repeat=REPEATS)) / number


def main():
    crane = craneplan.Crane()
    q = crane.equilibrium(crane.start_qa)
    q_list = q.tolist()
    rust = crane._time_fk(q, N, REPEATS)
    python = best(lambda: crane.fk(q), N)
    python_list = best(lambda: crane.fk(q_list), N // 4)
    rng = np.random.default_rng(1)
    Q = np.tile(q, (10_000, 1)) + rng.normal(0.0, 0.05, (10_000, 7))
    many = best(lambda: crane.fk_many(Q), 20) / len(Q)
    print(f"Rust loop, per call            {rust * 1e6:8.3f} us")
    print(f"Crane.fk(ndarray) from Python  {python * 1e6:8.3f} us")
    print(f"Crane.fk(list) from Python     {python_list * 1e6:8.3f} us")
    print(f"Crane.fk_many, per row         {many * 1e6:8.3f} us")
    print(f"overhead per call (ndarray)    {(python - rust) * 1e6:8.3f} us")


if __name__ == "__main__":
    main()
