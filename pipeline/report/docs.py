"""``make docs``: the docs' tables of results, rewritten from the files the runs wrote.

A generated block in a Markdown file is delimited by two comments::

    <!-- generated: table1 results/paper_wire -->
    ...   (rewritten by `make docs`; do not edit by hand)
    <!-- end generated -->

The first word names the table (:data:`BLOCKS`), the second the results folder (relative to
the repository root) it is read from, through the same readers as the reports
(:func:`pipeline.report.collect.collect_run`; a study's ``morris.csv``,
``active_bands.csv``, ``convergence.csv`` and ``measure_next.csv`` through
:func:`pipeline.report.collect.collect_study`; its ``samples.csv`` and ``timing.json``
through :func:`pipeline.report.samples.summarise`, the one block whose marker may name
more words after the folder: conditions on the study's inputs, ``nu_T<0.46``).
:func:`update_docs` rewrites every block whose folder holds a finished run and leaves the
others as they are; with ``check=True`` it writes nothing and returns the blocks that
differ from what it would write, which is what ``tests/test_report.py`` asserts is empty:
after any change of a result (a new default magnet placement, say) and ``make``, the docs
fail the tests until ``make docs`` has run.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

from pipeline.config.io import sha256_file
from pipeline.report.cells import cell, csv_cell, read_csv, read_json
from pipeline.report.collect import collect_run, collect_study
from pipeline.report.render import env, write_text
from pipeline.report.samples import summarise

__all__ = ["BLOCKS", "TAKES_ARGS", "find_blocks", "render_block", "update_docs", "update_text"]


def _table_files(target: Path) -> tuple[Path, Path]:
    """(table, record) of a csv block: a folder's ``table.csv``, or the ``.csv`` named."""
    table = target if target.suffix == ".csv" else target / "table.csv"
    return table, table.with_suffix(".json")


def _cell(text: str, spec: str) -> str:
    """A script table's cell as the docs show it: ``spec`` applied to its number (a true
    minus sign), its text when the spec is empty or it is not a number, "—" if empty."""
    if text == "":
        return "—"
    try:
        value = float(text)
    except ValueError:
        value = None
    if not spec or value is None:
        return text.replace("|", "\\|")
    if not math.isfinite(value):
        return ("−∞" if value < 0 else "∞") if math.isinf(value) else "nan"
    out = format(value, spec)
    if out.lstrip("+-").strip("0.") == "" and out.startswith("-"):
        out = out[1:]  # no "−0.00"
    return out.replace("-", "−")


def _script_table(target: Path) -> dict[str, Any]:
    """A script's table and its record (:func:`pipeline.config.tables.write_table`), its
    cells formatted; a ValueError when the table is not the one its record describes."""
    table, rec_path = _table_files(target)
    record = json.loads(rec_path.read_text())
    if sha256_file(table) != record["table_sha256"]:
        raise ValueError(f"{table}: not the table its record {rec_path.name} describes (changed "
                         "or cut short since its script wrote it): rerun make scripts")
    rows = read_csv(table)
    cols = record["columns"]
    header = list(rows[0]) if rows else [c["name"] for c in cols]
    if header != [c["name"] for c in cols]:
        raise ValueError(f"{table}: columns {header} are not its record's")
    return {"columns": [c["label"] for c in cols], "record": record,
            "rows": [[_cell(r[c["name"]], c["format"]) for c in cols] for r in rows]}


def _pivot(folder: Path, fname: str, row: str, col: str, fields: tuple[str, ...],
           rank: bool = False) -> dict[str, Any]:
    """The study's report with ``fname`` pivoted: one row per value of ``row``, one column
    per value of ``col`` (in file order), each cell the ``fields`` of that pair (None where
    the file has no such pair); with ``rank`` the rows by the mean of their first field
    over the columns, largest first."""
    doc = collect_study(folder)
    t = next(t for t in doc["tables"] if t["file"] == fname)
    at = {c: i for i, c in enumerate(t["columns"])}
    cols, cells = [], {}
    for r in t["rows"]:
        key, c = r[at[row]]["raw"], r[at[col]]["raw"]
        if c not in cols:
            cols.append(c)
        cells.setdefault(key, {})[c] = tuple(r[at[f]] for f in fields)

    def mean_first(key):  # cells with no value (an empty column) rank last, not a TypeError
        vals = [v[0]["value"] for v in cells[key].values() if v[0]["value"] is not None]
        return sum(vals) / len(vals) if vals else float("-inf")
    order = sorted(cells, key=mean_first, reverse=True) if rank else list(cells)
    doc["pivot"] = {"columns": cols,
                    "rows": [(k, [cells[k].get(c) for c in cols]) for k in order]}
    return doc


def _morris(folder: Path) -> dict[str, Any]:
    """morris.csv: (μ*, σ) per input and diameter, the inputs by their mean μ*."""
    return _pivot(folder, "morris.csv", "input", "diameter_mm", ("mu_star_mm", "sigma_mm"),
                  rank=True)


def _convergence(folder: Path) -> dict[str, Any]:
    """convergence.csv: (p50, p95, P(snapped)) per diameter and number of samples."""
    return _pivot(folder, "convergence.csv", "diameter_mm", "n_samples",
                  ("p50_mm", "p95_mm", "prob_snapped"))


def _measure(folder: Path) -> dict[str, Any]:
    """measure_next.csv: the side's S1, the tip's S1 and P(magnet side) if known, per input
    and diameter, the inputs by their mean side S1."""
    return _pivot(folder, "measure_next.csv", "input", "diameter_mm",
                  ("S1_side", "S1", "prob_magnet_side_if_known_min",
                   "prob_magnet_side_if_known_max"), rank=True)


def _mechanisms(folder: Path) -> dict[str, Any]:
    """mechanisms.csv as the report reads it, with the magnet's effect (passive − active,
    mm) per cell where both are numbers."""
    doc = collect_run(folder)
    for row in doc["mechanisms"]["rows"]:
        for c in row["cells"]:
            p, a = c["passive"]["value"], c["active"]["value"]
            c["effect"] = None if p is None or a is None else p - a
    return doc


def _air_bounds(folder: Path) -> dict[str, Any]:
    """air_bounds.csv and .json (``make air-bounds``): per input its range and the rows at
    its two ends and where it reaches the measurement; the nominal and joint rows."""
    doc = read_json(Path(folder) / "air_bounds.json") or {}
    rows = read_csv(Path(folder) / "air_bounds.csv")
    at = {(r["case"], r["input"]): {c: csv_cell(rows, "air_bounds.csv", i, c) for c in r}
          for i, r in enumerate(rows)}
    inputs = [{**{k: cell(v, f"air_bounds.json#inputs/{j}/{k}") for k, v in inp.items()},
               "name": inp["name"], "low_row": at.get(("low", inp["name"])),
               "high_row": at.get(("high", inp["name"])),
               "crossing": at.get(("crossing", inp["name"])),
               "crossing_fe": at.get(("crossing_fe", inp["name"]))}
              for j, inp in enumerate(doc.get("inputs", []))]
    spread = {k: [cell(v, f"air_bounds.json#{k}/{j}") for j, v in
                  enumerate(doc.get(k) or [None, None])]
              for k in ("wire_vs_fe_pct", "wire_vs_fe_distributed_pct")}
    return {"summary": doc, "inputs": inputs, "nominal": at.get(("nominal", "")),
            "joint_low": at.get(("joint_low", "all")), "joint_high": at.get(("joint_high", "all")),
            "measured": cell(doc.get("measured_mm"), "air_bounds.json#measured_mm"),
            "fe_rows": sum(1 for r in rows if r["tip_fe_mm"] != ""),
            "spread": spread}


def _tip_laws(folder: Path) -> dict[str, Any]:
    """tip_laws.csv (a mechanics run's gel law per needle and friction) as cells."""
    rows = read_csv(Path(folder) / "tip_laws.csv")
    cols = list(rows[0]) if rows else []
    return {"tip_laws": {"columns": cols,
                         "rows": [[csv_cell(rows, "tip_laws.csv", i, c) for c in cols]
                                  for i in range(len(rows))]}}


def _agreement(folder: Path) -> dict[str, Any]:
    """Every sweep's manifest (``forces/*/manifest.json``) per depth: the two load methods'
    differences (3-D resultant, section moments on the curved needle, their straight-beam
    projections) and the pipeline load's base moment against the one on the curved needle
    (its straight-beam reduction, relative)."""
    cases, rows = [], {}
    for man in sorted(Path(folder).glob("forces/*/manifest.json")):
        depths = read_json(man).get("depths") or []
        if not depths or "max_arc_moment_diff_rel" not in depths[0]:
            continue
        cases.append(man.parent.name)
        for d in depths:
            m0, arc = d.get("base_moment_Nm"), d.get("base_moment_arc_Nm")
            rows.setdefault(d["depth_mm"], {})[man.parent.name] = {
                "resultant": d.get("resultant_diff_rel"),
                "arc": d.get("max_arc_moment_diff_rel"),
                "straight": d.get("max_moment_diff_rel"),
                "reduction": m0 / arc - 1.0 if m0 is not None and arc else None,
            }
    return {"cases": cases, "rows": [(k, [rows[k].get(c) for c in cases])
                                     for k in sorted(rows)]}


def _shallow(folder: Path) -> dict[str, Any]:
    """shallow.csv of ``scripts/fem_shallow_study.py``, row by row, and its study.json."""
    import csv

    with open(Path(folder) / "shallow.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    num = {k for k in rows[0] if k not in ("mesh", "second")} if rows else set()
    return {"study": read_json(Path(folder) / "study.json"),
            "rows": [{k: (float(v) if v else None) if k in num else v for k, v in r.items()}
                     for r in rows]}


#: Generated tables: name → (template, files the folder must hold, reader of the folder).
BLOCKS = {
    "csv": ("docs_csv.md.j2", (), _script_table),  # a script's table; its files: _table_files
    "table1": ("docs_table1.md.j2", ("provenance.json", "table1.csv"), collect_run),
    "coupled": ("docs_coupled.md.j2", ("provenance.json", "comparison.csv"), collect_run),
    "checks": ("docs_checks.md.j2", ("provenance.json",), collect_run),
    "morris": ("docs_morris.md.j2", ("study.json", "morris.csv"), _morris),
    "bands": ("docs_bands.md.j2", ("study.json", "active_bands.csv"), collect_study),
    "convergence": ("docs_convergence.md.j2", ("study.json", "convergence.csv"), _convergence),
    "measure": ("docs_measure.md.j2", ("study.json", "measure_next.csv"), _measure),
    "mechanisms": ("docs_mechanisms.md.j2", ("provenance.json", "mechanisms.csv"), _mechanisms),
    "boundary": ("docs_boundary.md.j2", ("provenance.json", "boundary_check.csv"), collect_run),
    "air_bounds": ("docs_air_bounds.md.j2", ("air_bounds.json", "air_bounds.csv"), _air_bounds),
    "tip_laws": ("docs_tip_laws.md.j2", ("provenance.json", "tip_laws.csv"), _tip_laws),
    "agreement": ("docs_agreement.md.j2", ("provenance.json",), _agreement),
    "shallow": ("docs_shallow.md.j2", ("study.json", "shallow.csv"), _shallow),
    "inputs": ("docs_inputs.md.j2", ("study.json",), collect_study),
    "samples": ("docs_samples.md.j2", ("study.json", "samples.csv"), summarise),
}

#: The blocks whose marker may name arguments after the folder (conditions on the inputs).
TAKES_ARGS = ("samples",)


_BLOCK = re.compile(
    r"^(?P<open><!-- generated: (?P<name>[\w-]+) (?P<folder>[^\s>]+)"
    r"(?P<args>(?: (?!-->)\S+)*) -->\n)"
    r"(?P<body>.*?)"
    r"^(?P<close><!-- end generated -->)$",
    re.S | re.M,
)


def find_blocks(text: str) -> list[re.Match]:
    """The generated blocks of a Markdown text (ValueError on an unknown table name)."""
    blocks = list(_BLOCK.finditer(text))
    for b in blocks:
        if b["name"] not in BLOCKS:
            raise ValueError(f"generated block {b['name']!r}: unknown table (one of "
                             f"{', '.join(BLOCKS)})")
        if b["args"] and b["name"] not in TAKES_ARGS:
            raise ValueError(f"generated block {b['name']} {b['folder']}: takes no arguments "
                             f"after its folder (got{b['args']}; only {', '.join(TAKES_ARGS)} "
                             "does)")
    opened = len(re.findall(r"^<!-- generated:", text, re.M))
    if opened != len(blocks):
        raise ValueError(f"{opened} '<!-- generated:' markers but {len(blocks)} complete "
                         "blocks: every block needs its '<!-- end generated -->'")
    return blocks


def render_block(name: str, folder: Path, label: str, args: tuple[str, ...] = ()) -> str | None:
    """The body of a block from ``folder`` (``args``: the marker's words after the folder,
    for the blocks of :data:`TAKES_ARGS`); None when the folder has no finished run."""
    template, needs, reader = BLOCKS[name]
    files = _table_files(Path(folder)) if name == "csv" else [Path(folder) / f for f in needs]
    if not all(f.is_file() for f in files):
        return None
    doc: dict[str, Any] = reader(folder, *args)
    body = env("md").get_template(template).render(doc=doc, folder=label)
    return body.rstrip("\n") + "\n"


def update_text(text: str, root: Path) -> tuple[str, list[str], list[str]]:
    """``text`` with its blocks regenerated; also the blocks changed and those skipped."""
    out, pos, changed, skipped = [], 0, [], []
    for b in find_blocks(text):
        out.append(text[pos:b.start()])
        body = render_block(b["name"], Path(root) / b["folder"], b["folder"],
                            tuple(b["args"].split()))
        where = f"{b['name']} {b['folder']}"
        if body is None:
            skipped.append(where)
            body = b["body"]
        elif body != b["body"]:
            changed.append(where)
        out.append(b["open"] + body + b["close"])
        pos = b.end()
    out.append(text[pos:])
    return "".join(out), changed, skipped


def update_docs(files: list[Path], root: Path, check: bool = False) -> list[str]:
    """Regenerate the blocks of ``files`` (write nothing if ``check``); one line per block
    that changed (or, with ``check``, differs) and per block skipped for want of results."""
    lines = []
    for f in files:
        f = Path(f)
        text = f.read_text(encoding="utf-8")
        new, changed, skipped = update_text(text, root)
        verb = "differs from the results (run make docs)" if check else "rewritten"
        lines += [f"{f}: {c}: {verb}" for c in changed]
        lines += [f"{f}: {s}: skipped, no finished run there" for s in skipped]
        if changed and not check:
            write_text(f, new)
    return lines
