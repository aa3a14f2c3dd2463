"""Reference values from the IPC Toolkit (`pip install ipctk`) for Piola's
contact primitives: squared distances with gradients and Hessians, the
barrier and its derivatives, the edge-edge mollifier, and CCD times of
impact, on random and near-degenerate pairs. Written as JSON for
`crates/piola/tests/ipc_reference.rs` (CI runs this script first; see
docs/verification.md).

    python bench/ipctk_reference.py target/ipctk-reference.json
"""

import json
import sys

import ipctk
import numpy as np

rng = np.random.default_rng(20261218)


def unit():
    return rng.uniform(-1.0, 1.0, 3)


def pt_cases(n):
    """Point-triangle pairs: random, and points close to the plane, an edge or a corner."""
    cases = []
    for i in range(n):
        t = [unit() for _ in range(3)]
        kind = i % 4
        if kind == 0:
            p = unit()
        else:
            w = rng.dirichlet([1, 1, 1])
            if kind == 2:
                w = np.array([w[0] + w[1] + w[2] * 1e-6, 0.0, w[2] * (1 - 1e-6)])
                w = w / w.sum()
            if kind == 3:
                w = np.array([1.0 - 1e-7, 0.5e-7, 0.5e-7])
            n_ = np.cross(t[1] - t[0], t[2] - t[0])
            h = 10.0 ** rng.uniform(-8, -2) * rng.choice([-1, 1])
            p = w[0] * t[0] + w[1] * t[1] + w[2] * t[2] + h * n_ / np.linalg.norm(n_)
        cases.append([p, *t])
    return cases


def ee_cases(n):
    """Edge-edge pairs: random, nearly parallel (mollifier active), nearly touching."""
    cases = []
    for i in range(n):
        a0, a1, b0 = unit(), unit(), unit()
        kind = i % 4
        if kind == 0:
            b1 = unit()
        elif kind == 1:
            b1 = b0 + (a1 - a0) * rng.uniform(0.3, 1.5) + unit() * 10.0 ** rng.uniform(-5, -2)
        elif kind == 2:
            b1 = b0 + (a1 - a0) * rng.uniform(0.3, 1.5) + unit() * 1e-9
        else:
            s, t = rng.uniform(0.1, 0.9, 2)
            c = a0 + s * (a1 - a0)
            d = unit()
            n_ = np.cross(a1 - a0, d)
            c = c + n_ / np.linalg.norm(n_) * 10.0 ** rng.uniform(-8, -3)
            b0 = c - t * d
            b1 = c + (1 - t) * d
        cases.append([a0, a1, b0, b1])
    return cases


def pe2_cases(n):
    cases = []
    for i in range(n):
        p, e0, e1 = (rng.uniform(-1, 1, 2) for _ in range(3))
        if i % 2:
            s = rng.uniform(-0.2, 1.2)
            u = e1 - e0
            p = e0 + s * u + np.array([-u[1], u[0]]) * 10.0 ** rng.uniform(-8, -2)
        cases.append([p, e0, e1])
    return cases


def listed(points):
    return [list(map(float, p)) for p in points]


out = {"distances": [], "barriers": [], "mollifiers": [], "ccd": []}
for x in pt_cases(1000):
    out["distances"].append({
        "kind": "point_face", "x": listed(x),
        "type": ipctk.point_triangle_distance_type(*x).name,
        "value": ipctk.point_triangle_distance(*x),
        "gradient": ipctk.point_triangle_distance_gradient(*x).tolist(),
        "hessian": ipctk.point_triangle_distance_hessian(*x).tolist(),
    })
for x in ee_cases(1000):
    out["distances"].append({
        "kind": "edge_edge", "x": listed(x),
        "type": ipctk.edge_edge_distance_type(*x).name,
        "value": ipctk.edge_edge_distance(*x),
        "gradient": ipctk.edge_edge_distance_gradient(*x).tolist(),
        "hessian": ipctk.edge_edge_distance_hessian(*x).tolist(),
    })
    eps_x = 1e-3 * np.dot(x[1] - x[0], x[1] - x[0]) * np.dot(x[3] - x[2], x[3] - x[2])
    out["mollifiers"].append({
        "x": listed(x), "eps_x": float(eps_x),
        "value": ipctk.edge_edge_mollifier(*x, eps_x),
        "gradient": ipctk.edge_edge_mollifier_gradient(*x, eps_x).tolist(),
        "hessian": ipctk.edge_edge_mollifier_hessian(*x, eps_x).tolist(),
    })
for x in pe2_cases(500):
    out["distances"].append({
        "kind": "point_edge_2d", "x": listed(x),
        "type": ipctk.point_edge_distance_type(*x).name,
        "value": ipctk.point_edge_distance(*x),
        "gradient": ipctk.point_edge_distance_gradient(*x).tolist(),
        "hessian": ipctk.point_edge_distance_hessian(*x).tolist(),
    })
for _ in range(500):
    dhat = 10.0 ** rng.uniform(-8, 0)
    d = dhat * 10.0 ** rng.uniform(-6, 0)
    out["barriers"].append({
        "d": d, "dhat": dhat, "value": ipctk.barrier(d, dhat),
        "first": ipctk.barrier_first_derivative(d, dhat),
        "second": ipctk.barrier_second_derivative(d, dhat),
    })

additive = ipctk.AdditiveCCD(conservative_rescaling=0.9)
tight = ipctk.TightInclusionCCD(tolerance=1e-6, conservative_rescaling=1.0)
for i in range(1000):
    edge = i % 2 == 1
    x0 = ee_cases(1)[0] if edge else pt_cases(1)[0]
    x1 = [p + unit() * rng.uniform(0.1, 2.0) for p in x0]
    min_distance = 0.0 if i % 3 else 1e-3
    if edge:
        ha, ta = additive.edge_edge_ccd(*x0, *x1, min_distance=min_distance, tmax=1.0)
        ht, tt = tight.edge_edge_ccd(*x0, *x1, min_distance=min_distance, tmax=1.0)
    else:
        ha, ta = additive.point_triangle_ccd(*x0, *x1, min_distance=min_distance, tmax=1.0)
        ht, tt = tight.point_triangle_ccd(*x0, *x1, min_distance=min_distance, tmax=1.0)
    out["ccd"].append({
        "kind": "edge_edge" if edge else "point_face", "x0": listed(x0), "x1": listed(x1),
        # Without an impact before tmax = 1 the whole step is free: toi 1.
        "min_distance": min_distance, "additive_hit": ha, "additive_toi": ta if ha else 1.0,
        "tight_hit": ht, "tight_toi": tt if ht else 1.0,
    })

with open(sys.argv[1], "w") as f:
    json.dump(out, f)
print(f"wrote {sys.argv[1]}: {len(out['distances'])} distances, {len(out['ccd'])} CCD queries")
