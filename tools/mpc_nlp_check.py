#!/usr/bin/env python3
"""Independent check of the Clarabel MPC (orchestrator/src/control): solve the ORIGINAL nonlinear
MPC problem in the paper's natural variables with CasADi + IPOPT.

Variables: i_b, I_ex (MPC+ optimised mode), SC currents i_SC,k (k = 0..N-1), SC voltages v_k
(k = 1..N, v_0 measured), power mismatch parts m+_k, m-_k >= 0 and the slack s >= 0.
SC model: v_{k+1}^2 = v_k^2 - 2 Ts v_k i_SC,k / C (a nonlinear equality, the energy update written
in voltages), P_SC,k = v_k i_SC,k (bilinear). Cost, bounds and relaxed bands as in
orchestrator/src/control/FORMULATION.md; all N battery-current rows are kept (no reduction).

Usage: mpc_nlp_check.py CASES.json OUT.json
  CASES.json: {"cases": [{"params": <MpcParams as serialised by Rust>, "input": {t, p_demand_kw,
               soc_b, v_sc, r_s_hat}, "ipopt_tol"?: IPOPT's tol, default 1e-10}, ...]}
  OUT.json:   {"results": [{"objective", "i_b", "i_ex", "i_b_applied", "i_sc0", "success",
               "status", "ipopt_time_s"}, ...]}
"""

import json
import math
import sys
import time

try:
    import casadi as ca
except ImportError:  # the Rust test turns this into a failure with a set-up hint
    sys.stderr.write("casadi is not installed: run tools/setup.sh\n")
    sys.exit(3)


def injection(prm):
    inj = prm["injection"]
    mode = inj["mode"]
    if mode == "none":
        return "none", 0.0, 0.0
    if mode == "fixed":
        return "fixed", inj["f_hz"], inj["i_ex"]
    return "optimised", inj["f_hz"], None


class Nlp:
    """One IPOPT solver per parameter set; the per-case data enter as NLP parameters."""

    def __init__(self, prm, tol=1e-10):
        self.prm = prm
        lim = prm["limits"]
        n = prm["horizon"]
        ts = prm["ts"]
        mode, _, i_fixed = injection(prm)
        self.mode = mode
        self.n = n
        # parameters: p_d, soc_b, v0, r_s_hat, c_0..c_{N-1}
        par = ca.SX.sym("par", 4 + n)
        p_d, soc_b, v0, rs = par[0], par[1], par[2], par[3]
        c = [par[4 + k] for k in range(n)]

        i_b = ca.SX.sym("i_b")
        xs = [i_b]
        if mode == "optimised":
            i_ex = ca.SX.sym("i_ex")
            xs.append(i_ex)
        else:
            i_ex = i_fixed
        i_sc = ca.SX.sym("i_sc", n)
        v = ca.SX.sym("v", n)  # v_1..v_N
        mp = ca.SX.sym("mp", n)
        mm = ca.SX.sym("mm", n)
        s = ca.SX.sym("s")
        xs += [i_sc, v, mp, mm, s]
        x = ca.vertcat(*xs)
        self.nx = x.shape[0]
        v_ref = 0.9 * lim["v_sc_max"]

        vv = [v0] + [v[k] for k in range(n)]
        g, self.g_kind = [], []
        # SC voltage update (nonlinear equality)
        for k in range(n):
            # divided by v_ref^2 so the residual is O(1) like the other rows
            upd = vv[k + 1] ** 2 - (vv[k] ** 2 - 2.0 * ts * vv[k] * i_sc[k] / lim["c_sc"])
            g.append(upd / v_ref**2)
            self.g_kind.append("eq")
        # power balance with the bilinear SC power
        for k in range(n):
            ibk = i_b + i_ex * c[k]
            m = p_d - lim["v_b"] * ibk / 1000.0 - vv[k] * i_sc[k] / 1000.0
            g.append(m - (mp[k] - mm[k]))
            self.g_kind.append("eq")
        g.append(ca.sum1(mp) + ca.sum1(mm) - s)
        self.g_kind.append("balance")
        # battery current, every step
        for k in range(n):
            g.append(i_b + i_ex * c[k])
            self.g_kind.append("ib")
        # battery SoC over the horizon
        acc = 0
        for k in range(n):
            acc = acc + i_b + i_ex * c[k]
            g.append(soc_b - ts * acc / (3600.0 * lim["q_b_ah"]))
            self.g_kind.append("soc")

        cost = 0
        for k in range(n):
            cost += rs * (i_b + i_ex * c[k]) ** 2 + lim["r_sc"] * i_sc[k] ** 2
            cost += prm["lambda1"] * (vv[k + 1] - v_ref) ** 2
        if mode == "optimised":
            cost += n * prm["injection"]["lambda2"] / i_ex**2
        cost += prm["slack_weight_per_kw"] * s
        # same cost scale as the conic program, for comparable IPOPT tolerances
        nlp = {"x": x, "p": par, "f": cost / 1000.0, "g": ca.vertcat(*g)}
        opts = {
            "print_time": False,
            "ipopt": {
                "print_level": 0,
                "tol": tol,
                "constr_viol_tol": tol,
                "acceptable_tol": 10 * tol,
                "acceptable_constr_viol_tol": 10 * tol,
                "acceptable_iter": 5,
                "bound_relax_factor": 1e-12,
                "max_iter": 500 if tol >= 1e-10 else 3000,
                "mu_strategy": "adaptive",
            },
        }
        self.solver = ca.nlpsol("mpc", "ipopt", nlp, opts)

    def solve(self, inp):
        prm, lim, n = self.prm, self.prm["limits"], self.n
        ts = prm["ts"]
        mode, f, i_fixed = injection(prm)
        t = inp["t"]
        c = [math.cos(2 * math.pi * f * (t + k * ts)) for k in range(n)]
        v0 = inp["v_sc"]
        soc_b = inp["soc_b"]
        par = [inp["p_demand_kw"], soc_b, v0, inp["r_s_hat"]] + c
        v_lo = min(lim["soc_sc_min"] * lim["v_sc_max"], v0)
        v_hi = max(lim["soc_sc_max"] * lim["v_sc_max"], v0)
        s_lo = min(lim["soc_b_min"], soc_b)
        s_hi = max(lim["soc_b_max"], soc_b)
        inf = float("inf")

        # the battery bound applies to the drawn current i_b + I_ex c_k (rows "ib"), not to i_b
        lbx, ubx, x0 = [-inf], [inf], [0.0]
        if mode == "optimised":
            inj = prm["injection"]
            lbx.append(inj["i_ex_min"])
            ubx.append(inj["i_ex_max"])
            x0.append(0.5 * (inj["i_ex_min"] + inj["i_ex_max"]))
        lbx += [lim["i_sc_min"]] * n + [v_lo] * n + [0.0] * (2 * n) + [0.0]
        ubx += [lim["i_sc_max"]] * n + [v_hi] * n + [inf] * (2 * n) + [inf]
        x0 += [0.0] * n + [v0] * n + [0.0] * (2 * n) + [0.0]
        lbg, ubg = [], []
        for kind in self.g_kind:
            if kind == "eq":
                lbg.append(0.0)
                ubg.append(0.0)
            elif kind == "balance":
                lbg.append(-inf)
                ubg.append(prm["epsilon_kw"])
            elif kind == "ib":
                lbg.append(lim["i_b_min"])
                ubg.append(lim["i_b_max"])
            else:
                lbg.append(s_lo)
                ubg.append(s_hi)
        start = time.perf_counter()
        sol = self.solver(x0=x0, p=par, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        wall = time.perf_counter() - start
        stats = self.solver.stats()
        x = [float(xi) for xi in sol["x"].full().ravel()]
        i_b = x[0]
        off = 1
        if mode == "optimised":
            i_ex = x[1]
            off = 2
        else:
            i_ex = i_fixed
        i_sc = x[off : off + n]
        v = [v0] + x[off + n : off + 2 * n]
        # objective of the natural solution, evaluated like Plan::evaluate in Rust
        v_ref = 0.9 * lim["v_sc_max"]
        mism = [
            inp["p_demand_kw"] - lim["v_b"] * (i_b + i_ex * c[k]) / 1000.0 - v[k] * i_sc[k] / 1000.0
            for k in range(n)
        ]
        slack = max(0.0, sum(abs(m) for m in mism) - prm["epsilon_kw"])
        obj = 0.0
        for k in range(n):
            obj += inp["r_s_hat"] * (i_b + i_ex * c[k]) ** 2 + lim["r_sc"] * i_sc[k] ** 2
            obj += prm["lambda1"] * (v[k + 1] - v_ref) ** 2
        if mode == "optimised":
            obj += n * prm["injection"]["lambda2"] / i_ex**2
        obj += prm["slack_weight_per_kw"] * slack
        return {
            "objective": obj,
            "i_b": i_b,
            "i_ex": i_ex,
            "i_b_applied": i_b + i_ex * c[0],
            "i_sc0": i_sc[0],
            "success": bool(stats["success"]),
            "status": stats["return_status"],
            "ipopt_time_s": float(stats.get("t_wall_total", wall)),
            "wall_time_s": wall,
        }


def main():
    if len(sys.argv) != 3:
        sys.stderr.write(__doc__)
        sys.exit(2)
    with open(sys.argv[1]) as fh:
        cases = json.load(fh)["cases"]
    solvers = {}
    results = []
    for case in cases:
        tol = case.get("ipopt_tol", 1e-10)
        key = (json.dumps(case["params"], sort_keys=True), tol)
        if key not in solvers:
            solvers[key] = Nlp(case["params"], tol)
        results.append(solvers[key].solve(case["input"]))
    with open(sys.argv[2], "w") as fh:
        json.dump({"results": results}, fh)


if __name__ == "__main__":
    main()
