#!/usr/bin/env python3
"""How CasADi solves share one process, the planner node's layout (control solve on one thread,
route solve on another). A 3000-variable IPOPT solve (a Rosenbrock chain) runs in the background,
in a thread or in another process; meanwhile the main thread times, again and again:
a 10 ms sleep (is the GIL free?), a 20-variable IPOPT solve, and a 200-variable qrqp QP.

Run: OPENBLAS_NUM_THREADS=1 .venv/bin/python scripts/solver_threads_check.py"""
import multiprocessing as mp
import statistics
import threading
import time

import casadi as ca

BIG = 3000


def rosenbrock(n: int) -> ca.Function:
    x = ca.MX.sym("x", n)
    f = ca.sum1(100 * (x[1:] - x[:-1] ** 2) ** 2) + ca.sum1((1 - x[:-1]) ** 2)
    opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes", "ipopt.tol": 1e-12}
    return ca.nlpsol(f"rosenbrock{n}", "ipopt", {"x": x, "f": f}, opts)


def big_solve() -> None:
    rosenbrock(BIG)(x0=[-1.2 if i % 2 == 0 else 1.0 for i in range(BIG)])


def probes() -> dict:
    small = rosenbrock(20)
    x = ca.SX.sym("x", 200)
    qp = ca.qpsol("qp", "qrqp", {"x": x, "f": 0.5 * ca.dot(x, x) + ca.sum1(x), "g": ca.sum1(x)},
                  {"print_iter": False, "print_header": False, "print_info": False, "print_time": False})
    return {"sleep 10 ms (late by)": lambda: time.sleep(0.01),
            "IPOPT, 20 variables": lambda: small(x0=[-1.2] * 20),
            "qrqp QP, 200 variables": lambda: qp(lbg=-1, ubg=1)}


def timed(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return 1e3 * (time.perf_counter() - t0)


def main() -> None:
    print("median [ms] of each probe: alone | while the big IPOPT solve runs in a thread | in another process")
    for name, fn in probes().items():
        offset = 10.0 if name.startswith("sleep") else 0.0
        for _ in range(3):
            fn()
        row = [statistics.median([timed(fn) for _ in range(30)]) - offset]
        for background in (threading.Thread(target=big_solve), mp.Process(target=big_solve)):
            background.start()
            time.sleep(0.3)               # past the big problem's set-up
            times = []
            while background.is_alive():
                times.append(timed(fn))
            background.join()
            row.append(statistics.median(times) - offset)
        print(f"  {name:24s} {row[0]:7.2f} | {row[1]:7.2f} | {row[2]:7.2f}")


if __name__ == "__main__":
    main()
