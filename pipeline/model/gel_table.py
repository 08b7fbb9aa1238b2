"""A tabulated gel FE for studies: K_T/E_T and k_a/E_T per needle over a ν_T grid and the
sampled E_T range, interpolated, so that a study never runs the gel FE per sample.

The gel FE (:func:`tissue.gel_fe.gel_foundation`, 20-30 s of CPU a call) is linear in E_T
at fixed ν_T and geometry, but its "tip" mode has the decay length λ(E_T, ν_T) of
:func:`tissue.foundation.decay_length`, so K_T/E_T depends on E_T too (weakly: λ ∝
E_T^{-13/48}).  The table holds, per diameter, the FE's K_T/E_T at every (ν node, E node)
(the tip mode at that node's own λ, the one ``foundation("fe", ...)`` would run) and
k_a/E_T at every ν node; each node is one shared FE run (both E nodes' modes and the axial
mode on one assembly, :func:`tissue.gel_fe.gel_foundation_modes`) cached in the gel cache
(:func:`pipeline.config.paths.gel_cache`, or the folder given) under the key the FE itself
uses, so building a table twice solves nothing. The table is handed explicitly to
:func:`pipeline.model.setup.resolve` by whoever built it (a study's models).

Interpolation: in ν_T, the Lagrange polynomial through the nodes in t = 1 − 2ν_T (the FE
converges like 1 − 2ν as ν → 1/2, docs/tissue.md); in E_T, linear in log E_T between the
nodes.  A point outside the nodes' span is an error, not an extrapolation.  How far the
interpolation is from the FE at held-out points: ``scripts/gel_table_check.py``,
docs/results.md.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass

import numpy as np

from pipeline.config import paths

__all__ = ["GelTable", "build_table", "config_table", "nu_nodes"]

#: Relative slack on the nodes' span before a point counts as outside it.
_SLACK = 1e-9


def nu_nodes(low: float, high: float, n: int = 3) -> tuple[float, ...]:
    """``n`` ν nodes from ``low`` to ``high``, evenly spaced in t = 1 − 2ν (one node if
    ``low == high``)."""
    if low == high or n == 1:
        return (float(low),)
    t = np.linspace(1.0 - 2.0 * high, 1.0 - 2.0 * low, n)
    return tuple(float(v) for v in sorted((1.0 - t) / 2.0))


@dataclass(frozen=True)
class GelTable:
    """K_T/E_T and k_a/E_T (dimensionless: N/m² per Pa) per diameter tag, SI inputs.

    K_T_per_E[tag] : (n_nu, n_E) — the tip mode at each node's own λ;
    k_a_per_E[tag] : (n_nu,);
    EI[tag] : N·m² — the needle the λ was computed for; length : m, the embedded length.
    """

    nu: tuple[float, ...]
    E: tuple[float, ...]  #: Pa
    length: float
    EI: dict
    K_T_per_E: dict
    k_a_per_E: dict

    def _weights_nu(self, nu: float) -> np.ndarray:
        if len(self.nu) == 1:
            if abs(nu - self.nu[0]) > _SLACK:
                raise ValueError(f"nu_T = {nu:g}: the gel table was built at {self.nu[0]:g} "
                                 "only")
            return np.ones(1)
        t_nodes = 1.0 - 2.0 * np.asarray(self.nu)
        t = 1.0 - 2.0 * nu
        if not t_nodes.min() - _SLACK <= t <= t_nodes.max() + _SLACK:
            raise ValueError(f"nu_T = {nu:g}: outside the gel table's nodes "
                             f"{min(self.nu):g}-{max(self.nu):g}")
        w = np.ones(len(self.nu))
        for i, ti in enumerate(t_nodes):
            for j, tj in enumerate(t_nodes):
                if i != j:
                    w[i] *= (t - tj) / (ti - tj)
        return w

    def _weights_E(self, E: float) -> np.ndarray:
        if len(self.E) == 1:
            if abs(E / self.E[0] - 1.0) > _SLACK:
                raise ValueError(f"E_T = {E:g} Pa: the gel table was built at "
                                 f"{self.E[0]:g} Pa only")
            return np.ones(1)
        lo, hi = self.E[0], self.E[-1]
        if not lo * (1 - _SLACK) <= E <= hi * (1 + _SLACK):
            raise ValueError(f"E_T = {E / 1e3:g} kPa: outside the gel table's nodes "
                             f"{lo / 1e3:g}-{hi / 1e3:g} kPa")
        s = math.log(E / lo) / math.log(hi / lo)
        return np.array([1.0 - s, s])

    def foundation(self, tag: str, E: float, nu: float, EI: float, length: float):
        """(K_T, k_a) in N/m² for the needle ``tag`` at E_T ``E`` (Pa) and ν_T ``nu``."""
        if tag not in self.K_T_per_E:
            raise ValueError(f"{tag}: no such needle in the gel table ({', '.join(self.EI)})")
        if abs(EI / self.EI[tag] - 1) > 1e-9 or abs(length / self.length - 1) > 1e-9:
            raise ValueError(f"{tag}: the gel table was built for EI = {self.EI[tag]:g} N m^2 "
                             f"and L = {self.length * 1e3:g} mm, not {EI:g} and "
                             f"{length * 1e3:g}")
        wn, we = self._weights_nu(nu), self._weights_E(E)
        kt = float(wn @ np.asarray(self.K_T_per_E[tag]) @ we)
        ka = float(wn @ np.asarray(self.k_a_per_E[tag]))
        return E * kt, E * ka

    def fingerprint(self) -> str:
        """SHA-256 of the nodes and values (a study's cache key)."""
        doc = {"nu": self.nu, "E": self.E, "L": self.length, "EI": self.EI,
               "K_T_per_E": self.K_T_per_E, "k_a_per_E": self.k_a_per_E}
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()


def _node_run(args) -> list[tuple[float, float]]:
    """One (needle, ν node) FE run: [(K_T/E, k_a/E) per E node]; a worker of build_table."""
    from tissue.foundation import decay_length
    from tissue.gel_fe import gel_foundation_modes

    d, EI, length, v, E, cache_dir, fe_options = args
    modes = [("tip", decay_length(e, v, d, EI)) for e in E]
    res = gel_foundation_modes(1.0, v, d, length, modes=modes, cache_dir=cache_dir, **fe_options)
    return [(r.K_T, r.k_a) for r in res]  # per unit E


def build_table(needles: dict, length: float, nu: tuple[float, ...], E: tuple[float, ...], *,
                cache_dir=None, workers: int = 2, **fe_options) -> GelTable:
    """The table for ``needles`` ({tag: (d m, EI N·m²)}) at embedded ``length`` (m), over
    the ν nodes ``nu`` and the E_T nodes ``E`` (Pa, ascending; one or two), from the gel FE
    (``fe_options``: ``block``, ``mesh``), cached in ``cache_dir``; the runs not cached are
    solved ``workers`` processes at a time (the answers do not depend on it)."""
    if not 1 <= len(E) <= 2 or list(E) != sorted(E):
        raise ValueError(f"E nodes = {E!r}: one or two, ascending")
    from tissue.foundation import decay_length
    from tissue.gel_fe import is_cached

    jobs = [(d, float(EI), float(length), float(v), tuple(E), cache_dir, fe_options)
            for d, EI in needles.values() for v in nu]
    todo = [j for j in jobs if not all(
        is_cached(j[3], j[0], j[2], mode="tip", decay_length=decay_length(e, j[3], j[0], j[1]),
                  cache_dir=cache_dir, **fe_options) for e in E)]
    if workers > 1 and len(todo) > 1 and cache_dir is not None:  # the runs not cached, in parallel
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(min(workers, len(todo)),
                                 mp_context=multiprocessing.get_context("spawn")) as pool:
            list(pool.map(_node_run, todo))  # fills the cache
    results = [_node_run(j) for j in jobs]  # reads the cache (solves what is not in it)
    kt, ka, ei = {}, {}, {}
    it = iter(results)
    for tag, (_d, EI) in needles.items():
        rows = [next(it) for _ in nu]
        kt[tag] = [[k for k, _ in row] for row in rows]
        ka[tag] = [row[0][1] for row in rows]
        ei[tag] = float(EI)
    return GelTable(tuple(map(float, nu)), tuple(map(float, E)), float(length), ei, kt, ka)


def config_table(cfg, bounds: dict, workers: int = 2, cache_dir=None) -> GelTable | None:
    """With the elastic law's gel FE: the table of FE results over the sampled E_T and ν_T
    (``bounds``: {name: (low, high)} in the study's input units; else the config's values)
    that every sample reads; else None. ``cache_dir``: the gel cache (default
    :func:`pipeline.config.paths.gel_cache`)."""
    tissue = cfg.tissue
    if tissue.foundation != "elastic" or tissue.foundation_method != "fe":
        return None
    import needle
    e = tissue.youngs_modulus
    E = tuple(v * 1e3 for v in bounds["E_T_kPa"]) if "E_T_kPa" in bounds else (e,)
    nu = nu_nodes(*bounds["nu_T"]) if "nu_T" in bounds else (tissue.poisson_ratio,)
    if cfg.tissue_record is not None and "nu_T" in bounds and "E_T_kPa" not in bounds:
        # E_T read from the record at each sampled nu_T (needle_options): span them all
        E = tuple(sorted(e * (1 - v**2) / (1 - tissue.poisson_ratio**2) for v in
                         (nu[0], nu[-1])))
    needles = {paths.diameter_tag(c.diameter):
               (c.diameter, needle.section(c.diameter, cfg.model.youngs_modulus)[0])
               for c in cfg.cases}
    cache_dir = paths.gel_cache() if cache_dir is None else cache_dir
    return build_table(needles, cfg.model.depth, nu, E, cache_dir=cache_dir, workers=workers)
