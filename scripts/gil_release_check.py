#!/usr/bin/env python3
"""Does a CasADi IPOPT solve release the GIL? One thread solves a 3000-variable Rosenbrock chain;
the main thread meanwhile sleeps 10 ms at a time and counts how late each wake-up is. If the solve
held the GIL, the sleeps would wake only after it. Run: .venv/bin/python scripts/gil_release_check.py"""
import threading
import time

import casadi as ca


def main() -> None:
    n = 3000
    x = ca.MX.sym("x", n)
    f = ca.sum1(100 * (x[1:] - x[:-1] ** 2) ** 2) + ca.sum1((1 - x[:-1]) ** 2)
    solver = ca.nlpsol("s", "ipopt", {"x": x, "f": f},
                       {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-12})
    took = []

    def solve() -> None:
        t0 = time.perf_counter()
        solver(x0=[-1.2 if i % 2 == 0 else 1.0 for i in range(n)])
        took.append(time.perf_counter() - t0)

    worker = threading.Thread(target=solve)
    late = []
    worker.start()
    while worker.is_alive():
        t0 = time.perf_counter()
        time.sleep(0.01)
        late.append(time.perf_counter() - t0 - 0.01)
    worker.join()
    print(f"solve {took[0]:.2f} s; {len(late)} sleeps of 10 ms meanwhile, latest woke {1e3 * max(late):.1f} ms late")


if __name__ == "__main__":
    main()
