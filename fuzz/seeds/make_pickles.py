"""Writes the pickle seeds: a tiny SMAL-layout model (4 vertices, 2 joints) whose
`J_regressor` is a scipy `csc_matrix` and `shapedirs` a chumpy `Ch`, plus a shape-family
and a pose-prior pickle. scipy and chumpy are not needed: stand-in classes carry their
module names, which is all a pickle records. Run from fuzz/: python3 seeds/make_pickles.py
"""

import pickle
import sys
import types

import numpy as np


def stand_in(module, name):
    parts = module.split(".")
    for i in range(1, len(parts)):
        sys.modules.setdefault(".".join(parts[:i]), types.ModuleType(".".join(parts[:i])))
    mod = types.ModuleType(module)
    cls = type(name, (object,), {})
    cls.__module__ = module
    setattr(mod, name, cls)
    sys.modules[module] = mod
    return cls


Csc = stand_in("scipy.sparse.csc", "csc_matrix")
Ch = stand_in("chumpy.ch", "Ch")

rng = np.random.default_rng(0)
v, j, k = 4, 2, 2
weights = np.zeros((v, j))
weights[:2, 0] = 1.0
weights[2:, 1] = 1.0
jreg = Csc()
jreg.__dict__.update(
    _shape=(j, v),
    data=np.full(4, 0.5),
    indices=np.array([0, 0, 1, 1], dtype=np.int32),
    indptr=np.array([0, 1, 2, 3, 4], dtype=np.int32),
    maxprint=50,
)
shapedirs = Ch()
shapedirs.__dict__.update(x=rng.normal(size=(v, 3, k)) * 0.01)
model = {
    "v_template": np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=np.float64),
    "f": np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]], dtype=np.uint32),
    "shapedirs": shapedirs,
    "posedirs": rng.normal(size=(v, 3, 9 * (j - 1))) * 0.01,
    "weights": weights,
    "kintree_table": np.array([[4294967295, 0], [0, 1]], dtype=np.uint32),
    "J_regressor": jreg,
    "J": np.array([[0, 0, 0], [0.5, 0.5, 0.5]]),
    "bs_style": "lbs",
    "bs_type": "lrotmin",
}
families = {
    "cluster_means": [np.zeros(k), np.ones(k) * 0.1],
    "cluster_cov": [np.eye(k), np.eye(k) * 2.0],
}
prior = {"mean_pose": np.zeros(3 * j), "pic": np.eye(3 * j)}

for name, obj, proto in [
    ("model_p2.pkl", model, 2),
    ("model_p4.pkl", model, 4),
    ("families_p2.pkl", families, 2),
    ("pose_prior_p2.pkl", prior, 2),
]:
    with open(f"seeds/pickle/{name}", "wb") as f:
        pickle.dump(obj, f, protocol=proto)
