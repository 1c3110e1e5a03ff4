"""The results pages: rendered when the site is built from the files the commands and sweeps
wrote (``docs/bench.json`` from ``coco bench``, ``docs/reproduction/`` from ``coco reproduce``,
``docs/<study>.md`` from ``coco sweep``), each stamped with the commit that last wrote its
files and the machine they record. The prose of these pages names no number: every number
comes from a file (``tests/test_docs.py`` checks it).
"""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

DOCS = Path(__file__).resolve().parents[1]
ROOT = DOCS.parent

#: the results pages that are files a command wrote, and the command (page -> (files, command))
WRITTEN = {
    "settling.md": (["settling.md"], "coco sweep experiments/settling.toml"),
    "loss_sweep.md": (["loss_sweep.md"], "coco sweep experiments/loss_sweep.toml"),
    "information_analytic.md": (["information_analytic.md"],
                                "coco sweep experiments/information_analytic.toml"),
    "information_ns3.md": (["information_ns3.md"], "coco sweep experiments/information_ns3.toml"),
    "ns3-reproduce.md": (["ns3-reproduce.md"], "coco sweep experiments/ns3_reproduce.toml"),
    "ns3-settling.md": (["ns3-settling.md"], "python experiments/ns3_settling_diagnostics.py"),
    "consensus_sweep.md": (["consensus_sweep.md"], "coco sweep experiments/consensus.toml"),
    "consensus_sweep_new_seeds.md": (["consensus_sweep_new_seeds.md"],
                                     "coco sweep experiments/consensus_new_seeds.toml --seeds 100,...,119"),
    "consensus_negotiation.md": (["consensus_negotiation.md"],
                                 "coco sweep experiments/consensus_negotiation.toml"),
    "consensus_diagnostics_analytic.md": (["consensus_diagnostics_analytic.md"],
                                          "python experiments/consensus_diagnostics.py "
                                          "--backend analytic"),
    "consensus_diagnostics_ns3.md": (["consensus_diagnostics_ns3.md"],
                                     "python experiments/consensus_diagnostics.py --backend ns3"),
    "connectivity_sweep.md": (["connectivity_sweep.md"], "coco sweep experiments/connectivity.toml"),
    "connectivity_ns3.md": (["connectivity_ns3.md"],
                            "coco sweep experiments/connectivity_ns3.toml"),
    "connectivity_disk.md": (["connectivity_disk.md"],
                             "coco sweep experiments/connectivity_disk.toml"),
    "connectivity_soft.md": (["connectivity_soft.md"],
                             "coco sweep experiments/connectivity_soft.toml"),
    "city_norm.md": (["city_norm.md"], "coco sweep experiments/city_norm.toml"),
    "connectivity_bound.md": (["connectivity_bound.md"],
                              "python experiments/connected_bound.py runs/connectivity "
                              "--out docs/connectivity_bound.md"),
}
#: the generated results pages and the files they are rendered from
RENDERED = {
    "results/reproduction.md": ["reproduction/summary.md", "reproduction/claims.json",
                                "reproduction/summary.csv", "reproduction/perfect/summary.md"],
    "results/performance.md": ["bench.json"],
}

STAMP_START = '<div class="provenance" markdown>'
STAMP_END = "</div>"


def commit_of(paths) -> str:
    """The newest commit that changed any of ``paths`` (under docs/): short hash and date."""
    try:
        out = subprocess.run(
            ["git", "log", "-1", "--format=%h %cs", "--", *[str(DOCS / p) for p in paths]],
            cwd=ROOT, capture_output=True, text=True, timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        out = ""
    return f"`{out.split()[0]}` ({out.split()[1]})" if out else "not in a git checkout"


def stamp(paths, command: str, machine: str | None = None) -> str:
    """The provenance block of a results page: its files, the command that writes them, the
    commit that last wrote them and the machine they record."""
    files = ", ".join(f"`docs/{p}`" for p in paths)
    machine = machine or ("not recorded in the files (written before `coco sweep` recorded its "
                          "machine: rerun the command to record it)")
    return (f"{STAMP_START}\n\n!!! info \"Where these numbers come from\"\n"
            f"    Rendered from {files}, written by `{command}`; last written in commit "
            f"{commit_of(paths)}; machine: {machine}.\n\n{STAMP_END}\n")


def strip_stamp(markdown: str) -> str:
    """``markdown`` without its provenance block (whose hash and date are no results)."""
    while STAMP_START in markdown:
        head, rest = markdown.split(STAMP_START, 1)
        markdown = head + rest.split(STAMP_END, 1)[1]
    return markdown


def _body(md: str) -> str:
    """A written Markdown file without its first heading (the page supplies its own)."""
    lines = md.strip("\n").splitlines()
    if lines and lines[0].startswith("# "):
        lines = lines[1:]
    return "\n".join(lines).strip("\n") + "\n"


def reproduction() -> str:
    files = RENDERED["results/reproduction.md"]
    made = re.search(r"^\*Made with cocogames .*? on (.*)\.\*$",
                     (DOCS / "reproduction/summary.md").read_text(), re.M)
    parts = ["# Reproduction of the paper's Section V", "",
             stamp(files, "coco reproduce --trials 20 --out runs/reproduce",
                   made.group(1) if made else None),
             "Final average UE RSS and the claims with their verdicts, as `coco reproduce` "
             "wrote them (`summary.md`; every column per configuration is in `summary.csv`). "
             "How to rerun it and what each figure shows: [Reproducing the paper]"
             "(../reproducing.md).", "",
             "## Network information (the default)", "",
             _body((DOCS / "reproduction/summary.md").read_text()), "",
             "## Perfect information", "",
             _body((DOCS / "reproduction/perfect/summary.md").read_text()), "",
             "## Figures", ""]
    for png in sorted((DOCS / "reproduction").glob("fig*.png")):
        parts += [f"![{png.stem}](../reproduction/{png.name})", ""]
    return "\n".join(parts) + "\n"


def _fmt(x: float) -> str:
    return f"{x:.3g}" if abs(x) < 100 else f"{x:.0f}"


def performance() -> str:
    bench = json.loads((DOCS / "bench.json").read_text())
    m = bench["machine"]
    machine = (f"{m.get('platform')}, Python {m.get('python')}, {m.get('cpu_count')} CPUs, "
               f"measured {bench.get('date_utc')}"
               + (f" at commit `{bench['commit']}`" if bench.get("commit") else ""))
    parts = ["# Performance", "",
             stamp(["bench.json"], "coco bench --full --json docs/bench.json --plot docs/scaling.png",
                   machine),
             "Medians of the repeats `coco bench` timed (seconds). What the parts are and how "
             "the kernels were made fast: [Performance](../speed.md).", "",
             "## Whole-swarm stage time", "",
             "| n | " + " | ".join(f"`{m}` coverage: median (s)" for m in bench["scaling"]) + " |",
             "|---|" + "---|" * len(bench["scaling"])]
    sizes = sorted({n for s in bench["scaling"].values() for n in s["n_uavs"]})
    for n in sizes:
        cells = [_fmt(s["median_s"][s["n_uavs"].index(n)]) if n in s["n_uavs"] else "–"
                 for s in bench["scaling"].values()]
        parts.append(f"| {n} | {' | '.join(cells)} |")
    parts += ["", "| coverage | fitted exponent | over n = |", "|---|---|---|"]
    for mode, s in bench["scaling"].items():
        parts.append(f"| `{mode}` | {s['exponent']:.2f} | "
                     f"{', '.join(str(n) for n in s['fit_n_uavs'])} |")
    parts += ["", "Where a whole-swarm stage's time goes (the parts the simulator records, median "
              "milliseconds; peak memory of the case's process in MB):", "",
              "| coverage | n | stage | roi | network | messages | controller | metrics | "
              "recording | other | peak MB |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in bench["cases"]:
        p = c["params"]
        if c["group"] == "swarm":
            cells = [_fmt(p[f"{k}_median_s"] * 1e3) if f"{k}_median_s" in p else "–"
                     for k in ("roi", "network", "messages", "controller", "metrics", "recording",
                               "other")]
            peak = _fmt(p["peak_rss_mb"]) if "peak_rss_mb" in p else "–"
            parts.append(f"| `{p['coverage']}` | {p['n_uavs']} | {_fmt(c['median_s'] * 1e3)} | "
                         f"{' | '.join(cells)} | {peak} |")
    parts += ["", "![whole-swarm stage time against n](../scaling.png)", "",
              "## One UAV's local stage", "",
              "| solver | coverage | neighbours | cells | median (ms) |", "|---|---|---|---|---|"]
    for c in bench["cases"]:
        p = c["params"]
        if c["group"] == "local" and p.get("part") == "total":
            parts.append(f"| {p['solver']} | `{p['coverage']}` | {p['neighbours']} | "
                         f"{p['cells']} | {_fmt(c['median_s'] * 1e3)} |")
    parts += _twin_cases(bench)
    parts += ["", "## Whole runs", "", "| case | median (s) |", "|---|---|"]
    parts += [f"| `{c['name']}` | {_fmt(c['median_s'])} |" for c in bench["cases"]
              if c["group"] == "run"]
    return "\n".join(parts) + "\n"


#: the groups timed beside a twin run in the same process: (group, what, the twin's key in
#: ``params``, what the twin is)
TWINS = (("city", "`city` preset, first stages of dispersal", "roi_s",
          "the paper's weights (`coverage_norm = \"roi\"`)"),
         ("connectivity", "keeping the LMST links (`keep_connected = \"lmst\"`)", "without_s",
          "without"),
         ("negotiation", "negotiation rounds (`[information] negotiation_rounds`)", "without_s",
          "without"),
         ("executor", "games in worker processes (`executor = \"processes\"`)", "threads_s",
          "threads"))


def _twin_cases(bench: dict) -> list[str]:
    """The whole-stage cases timed beside a twin (``scale`` unless said), as table rows."""
    rows = [c for c in bench["cases"] if c["group"] in {g for g, *_ in TWINS}]
    if not rows:
        return []
    out = ["", "## Options and scenarios, each beside a twin run", "",
           "Stages 1–3 after the first (medians, seconds), each timed beside a twin run in the "
           "same process that differs in one key (`scale` preset, network information, unless "
           "said):", "", "| case | what | median (s) | twin | twin median (s) |",
           "|---|---|---|---|---|"]
    for group, what, key, twin in TWINS:
        for c in rows:
            if c["group"] == group and key in c["params"]:
                t = c["params"][key]
                out.append(f"| `{c['name']}` | {what} | {_fmt(c['median_s'])} | {twin} | "
                           f"{_fmt(t)} |")
    return out


#: the performance targets the stage game was built to (the project's, not measured):
#: (what, case name in bench.json, field, target, unit, scale to the unit)
TARGETS = (
    ("whole stage, n = 1000", "swarm/fixed/n1000", "median_s", 1.0, "s", 1.0),
    ("whole stage, n = 10 000", "swarm/fixed/n10000", "median_s", 12.0, "s", 1.0),
    ("growth exponent, n = 1000 to 10 000", "scaling/fixed", "exponent", 1.15, "", 1.0),
    ("peak memory, n = 10 000", "swarm/fixed/n10000", "peak_rss_mb", 4.0, "GB", 1e-3),
    ("whole stage, `expected` coverage, n = 1000", "swarm/expected/n1000", "median_s", 4.0, "s",
     1.0),
    ("one UAV's local stage, `fixed`, \\|N_i\\| = 8, 1000 cells", "local/fast/fixed/N8/R1000/total",
     "median_s", 2.0, "ms", 1e3),
    ("one UAV's local stage, `expected`, \\|N_i\\| = 8, 1000 cells",
     "local/fast/expected/N8/R1000/total", "median_s", 10.0, "ms", 1e3),
)


def _bench_value(bench: dict, case: str, field: str):
    if case.startswith("scaling/"):
        return bench["scaling"].get(case.split("/", 1)[1], {}).get(field)
    for c in bench["cases"]:
        if c["name"] == case:
            return c.get(field, c["params"].get(field))
    return None


def targets() -> str:
    """The targets against ``docs/bench.json``: each measured value and whether it is met
    (a fragment the performance page of the concepts includes; the targets are constants)."""
    bench = json.loads((DOCS / "bench.json").read_text())
    rows = ["| target | value | measured (`docs/bench.json`) |", "|---|---|---|"]
    for what, case, field, target, unit, scale in TARGETS:
        value = _bench_value(bench, case, field)
        if value is None:
            rows.append(f"| {what} | ≤ {target:g} {unit} | not in the file |".replace("  |", " |"))
            continue
        value *= scale
        verdict = "met" if value <= target else "not met"
        u = f" {unit}" if unit else ""
        rows.append(f"| {what} | ≤ {target:g}{u} | **{_fmt(value)}{u}: {verdict}** |")
    return "\n".join(rows) + "\n"


#: tables computed from written files for other pages (not pages of their own)
FRAGMENTS = {"fragments/targets.md": (targets, ["bench.json"])}


def pages() -> dict[str, str]:
    """``{path under docs/: markdown}`` of the generated results pages."""
    return {"results/reproduction.md": reproduction(), "results/performance.md": performance()}


_TABLE = re.compile(r"^<!-- table: ([\w./-]+)#(.+?) -->$", re.M)


def first_table(file: str, heading: str) -> str:
    """The first Markdown table under ``## heading`` of the written file ``docs/<file>`` (or
    of a rendered results page), or, when ``heading`` is a number N, the file's N-th table."""
    if file in FRAGMENTS:
        text = FRAGMENTS[file][0]()
    else:
        text = pages()[file] if file in RENDERED else (DOCS / file).read_text()
    if heading.isdigit():
        tables = re.findall(r"(?:^\|.*\n?)+", text, flags=re.M)
        if len(tables) < int(heading):
            raise SystemExit(f"docs/{file} has no table {heading}")
        return tables[int(heading) - 1].rstrip("\n")
    parts = re.split(r"^## ", text, flags=re.M)
    section = next((s for s in parts[1:] if s.split("\n", 1)[0].strip() == heading), None)
    if section is None:
        raise SystemExit(f"docs/{file} has no section '## {heading}'")
    lines = section.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    end = next((i for i in range(start, len(lines)) if not lines[i].startswith("|")), len(lines))
    return "\n".join(lines[start:end])


def include_tables(markdown: str) -> str:
    """Every ``<!-- table: FILE#HEADING -->`` line replaced by that table of the written file,
    so that a page shows a command's table without copying its numbers."""
    def table(m):
        file = m.group(1)
        sources = RENDERED.get(file) or (FRAGMENTS[file][1] if file in FRAGMENTS else [file])
        source = ", ".join(f"`docs/{f}`" for f in sources)
        return (first_table(file, m.group(2)) + f"\n\n*(The table of {source}, as the command "
                "wrote it.)*")
    return _TABLE.sub(table, markdown)


def page_stamp(src_uri: str) -> str | None:
    """The provenance block to put at the top of a written results page, or None."""
    if src_uri not in WRITTEN:
        return None
    files, command = WRITTEN[src_uri]
    made = re.search(r"^\*Made with cocogames .*? on (.*)\.\*$", (DOCS / files[0]).read_text(), re.M)
    return stamp(files, command, made.group(1) if made else None)
