"""The globalization aids compared, their target, and the maps of the convergence region."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from lftid.estimation.globalization import observed_states

from . import figures
from .outcomes import _line, _Outcome, _stats
from .report import _md_table, _num
from .settings import _SHORT, METHODS, _Protocol, _slug
from .state import _Study


def _aid_table(st: _Study, outcomes: Sequence[_Outcome], best: str | None,
               protocol: _Protocol) -> dict[str, Any]:
    """Section 6 (or 8): each aid's share of starts reaching the truth, per grid and method."""
    s, g = st.settings, protocol.grid
    rows, data = [], []
    n_coarse = len(s.map_th_factors[::s.aid_map_stride])
    coarse = f"map {n_coarse}x{n_coarse}"
    full = f"map {s.map_size}x{s.map_size}"
    tables = [("line", ("plain", *protocol.aids)), (coarse, ("plain", *protocol.aids))]
    whole = protocol.full_map and s.best_aid_whole_map  # the best aid on the whole map
    if protocol.full_map:
        tables.append((full, ("plain",) + ((best,) if best and whole else ())))
    for grid, aids in tables:
        for aid in aids:
            for mt in METHODS:
                outs = [o for o in outcomes if o.aid == aid and o.method == mt and (
                    o.grid == g(grid) or (o.grid == g("map") and grid == full) or (
                        o.grid == g("map") and grid == coarse
                        and s.on_coarse_map(o.th, o.be)))]
                if not outs:
                    continue
                d = _stats(outs)
                d.update(grid=grid, aid=aid, method=mt)
                data.append(d)
                sp = f"{d['same_as_plain'][0]}/{d['same_as_plain'][1]}" \
                    if d["same_as_plain"][1] else "-"
                kp = f"{d['truth_kept'][0]}/{d['truth_kept'][1]}" \
                    if d["truth_kept"][1] else "-"
                rows.append([grid, aid, _SHORT[mt], f"{d['truth']}/{d['n']}",
                             f"{d['fraction_truth']:.2f}", str(d["elsewhere"]),
                             _num(d["median_steps"]), _num(d["median_simulations"]), sp, kp,
                             f"{d['mean_wall_time']:.2f}"])
    measured = observed_states(st.uav.lft, st.uav.lft.parameter_vector(st.truth),
                               st.uav.lft.n_inputs)
    target = _target(st, outcomes, best, protocol)
    result = {"rows": data, "best": best, "target": target,
              "grids": {"line": "line", "coarse_map": coarse, "map": full},
              "measured_start_applicable": bool(measured)}
    text = _md_table(["grid", "aid", "method", "to truth", "fraction", "elsewhere",
                      "median steps", "median re-sims", "same as plain", "truth kept",
                      "s/run"], rows)
    head = (["## 6. Globalization aids", ""] if protocol.paper else
            ["## 8. Globalization aids with the initial state known", "",
             protocol.description, ""])
    st.md += [*head,
              f"`line`: th = {s.th_factor:g} th_true, be0 from {min(s.be_line):g}x to "
              f"{max(s.be_line):g}x the truth ({len(s.be_line)} guesses); `{full}`: the "
              f"grid of section 7{'' if protocol.full_map else ', not run here'}; `{coarse}`: "
              + ("its points" if s.aid_map_stride == 1 else
                 f"one point in {s.aid_map_stride} along each of its axes")
              + ", where every aid runs. Median steps and "
              "re-simulations over the runs that reached the truth; \"same as plain\": of the "
              "starts where the plain procedure converged, those where the aided run reached "
              "the same solution; \"truth kept\": of the starts where the plain procedure "
              "reached the truth, those where the aided run reached it too. Best aid "
              "(largest share reaching the truth on the line and "
              f"the coarse map together, then fewer re-simulations): **{best}**." +
              ("" if measured else " `start=\"measured\"` does not apply: the pitch rate is "
               "not one of the model's states."), "", text, "",
              target["text"], ""]
    st.say(f"\nGlobalization aids ({protocol.name})\n" + text + "\n" + target["text"])
    name = _coarse_maps_figure(st, outcomes, protocol)
    st.md += ["Every aid on the coarse map (same colours as section 7):", "",
              f"![aids on the coarse map]({name})", ""]
    return result


def _target(st: _Study, outcomes: Sequence[_Outcome], best: str | None,
            protocol: _Protocol) -> dict[str, Any]:
    """The globalization target: the truth from the paper's whole grid and 90 % of the map."""
    s = st.settings
    if best is None:
        return {"text": "No aid was run.", "met": None}
    whole = protocol.full_map and s.best_aid_whole_map
    n = s.map_size if whole else len(s.map_th_factors[::s.aid_map_stride])
    res, parts = {}, []
    for mt in METHODS:
        line = [o for o in _line(outcomes, protocol.grid("line"), best, mt, s.be_paper) if o]
        grid = [o for o in outcomes if o.grid == protocol.grid("map") and o.aid == best
                and o.method == mt]
        n_line = sum(o.outcome == "truth" for o in line)
        frac = sum(o.outcome == "truth" for o in grid) / len(grid) if grid else float("nan")
        res[mt] = {"paper_grid": [n_line, len(line)], "map_fraction": frac,
                   "met": n_line == len(line) and frac >= 0.9}
        parts.append(f"{_SHORT[mt]} {n_line}/{len(line)} of the paper's grid and "
                     f"{100 * frac:.0f} % of the {n} x {n} {'' if whole else 'coarse '}map")
    met = any(v["met"] for v in res.values())
    text = (f"The globalization target (the best aid reaches the truth from every guess of the "
            f"paper's grid and from at least 90 % of the map): with {best}, " + "; ".join(parts) +
            (": met." if met else ": not met."))
    return {"per_method": res, "met": met, "text": text, "map_size": n}


def _coarse_maps_figure(st: _Study, outcomes: Sequence[_Outcome], protocol: _Protocol) -> str:
    """Every aid (columns) and method (rows) on the coarse map; returns the file's name."""
    s = st.settings
    k = s.aid_map_stride
    aids = ("plain", *protocol.aids)
    panels = {(mt, aid): [o for o in outcomes if o.grid == protocol.grid("map") and o.aid == aid
                          and o.method == mt and s.on_coarse_map(o.th, o.be)]
              for mt in METHODS for aid in aids}
    fig = figures.coarse_maps(panels, METHODS, aids, s.map_th_factors[::k],
                              s.map_be_factors[::k], be_true=st.truth["be"],
                              guess=(s.th_factor, s.be_table2))
    return st.figure(fig, protocol.file("maps_aids_coarse.png"))


def _maps(st: _Study, outcomes: Sequence[_Outcome], best: str | None,
          protocol: _Protocol) -> dict[str, Any]:
    """Maps of the outcome over the 2-D grid of guesses, plain and with the best aid."""
    s = st.settings
    k = 1 if protocol.full_map else s.aid_map_stride
    ths, bes = s.map_th_factors[::k], s.map_be_factors[::k]
    result: dict[str, Any] = {"th_factors": ths.tolist(), "be_factors": bes.tolist(),
                              "axes": "code[i][j]: be factor i, th factor j; 2 truth, "
                                      "1 elsewhere, 0 diverged"}
    legend = (f"Guesses: th1 and th2 scaled by one factor ({s.map_th[0]:g}x-{s.map_th[1]:g}x) "
              f"against be ({s.map_be[0]:g}x-{s.map_be[1]:g}x the truth), both log-spaced, "
              f"{ths.size} x {bes.size}; {protocol.name}. Green: "
              "converged to the correct solution (darker: more steps, the number in the "
              "cell); orange: converged elsewhere; grey: diverged. +: the truth; x: the "
              "paper's guess (1.5 th_true, 2 be_true).")
    md = (["## 7. Maps of the convergence region", "", legend, ""] if protocol.paper else
          ["Maps with the initial state known, without and with the best aid:", "", legend,
           ""])
    # the best aid has a map of its own where it ran on every point of it
    whole = not protocol.full_map or s.best_aid_whole_map
    for aid in ("plain",) + ((best,) if best and whole else ()):
        panels = {}
        for mt in METHODS:
            outs = [o for o in outcomes if o.grid == protocol.grid("map") and o.aid == aid
                    and o.method == mt]
            d = _stats(outs)
            panels[mt] = (outs, f"{_SHORT[mt]}: {d['truth']}/{d['n']} to the truth")
        fig, store = figures.convergence_maps(
            panels, ths, bes, f"{protocol.name}; {aid}", be_true=st.truth["be"],
            guess=(s.th_factor, s.be_table2), numbers=s.map_size <= 16)
        name = st.figure(fig, protocol.file(f"map_{_slug(aid)}.png"))
        result[aid] = store
        md += [f"![map {aid}]({name})", ""]
    st.md += md
    return result
