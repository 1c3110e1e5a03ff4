"""The documentation site (mkdocs.yml, docs/): its generated reference is complete, its
results pages take every number from a file a command wrote, and its commands and code run."""

import dataclasses
import re
import sys
from pathlib import Path

import click
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "hooks"))

import reference  # noqa: E402
import results  # noqa: E402

from cocogames.apps.cli import main  # noqa: E402


def _walk(cmd, path="coco"):
    yield path, cmd
    if isinstance(cmd, click.Group):
        for name, sub in cmd.commands.items():
            yield from _walk(sub, f"{path} {name}")


def test_cli_reference_lists_every_command_and_option():
    """Oracle: click itself: every command of `coco` has a section of the generated page, and
    every one of its options (each spelling) and arguments appears in that section's table."""
    page = reference.cli_markdown()
    sections = dict(re.findall(r"^## `([^`]+)`\n(.*?)(?=^## `|\Z)", page, flags=re.S | re.M))
    for path, cmd in _walk(main):
        assert path in sections, f"{path} has no section"
        for p in cmd.params:
            if isinstance(p, click.Argument):
                assert f"`{p.human_readable_name}`" in sections[path], (path, p.name)
            else:
                for opt in p.opts + p.secondary_opts:
                    assert f"`{opt}`" in sections[path], (path, opt)


def test_scenario_reference_lists_every_key_with_its_default_and_meaning():
    """Oracle: the dataclasses of cocogames.config: every field of Scenario and of each of its
    sections has a row in its table, whose default cell is the dataclass default, and whose
    meaning is its numpydoc Attributes entry (none missing, none of a field that is gone)."""
    from cocogames.config import Scenario
    page = reference.scenario_markdown()
    tables = dict(re.findall(r"^## (.*?)\n(.*?)(?=^## |\Z)", page, flags=re.S | re.M))
    section_fields = [f for f in dataclasses.fields(Scenario)
                      if dataclasses.is_dataclass(f.default_factory)]
    assert len(tables) == 1 + len(section_fields)
    for table, cls in reference.sections():
        title = "top level (`[scenario]`)" if table == "scenario" else f"`[{table}]`"
        body = tables[title]
        docs = reference.attributes(cls)
        fields = reference.keys(cls)
        assert set(docs) == {f.name for f in fields}, (table, set(docs) ^ {f.name for f in fields})
        for f in fields:
            row = next(line for line in body.splitlines() if line.startswith(f"| `{f.name}` |"))
            cells = [c.strip() for c in row.strip("|").split(" | ")]
            default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            if default is None:
                assert cells[2] == "omitted", row
            elif isinstance(default, str):
                assert cells[2] == f'`"{default}"`', row
            elif not isinstance(default, bool):
                assert cells[2].strip("`") == repr(default), row
            assert docs[f.name][2] and cells[4], f"{table}.{f.name} has no meaning"


def test_scenario_units_are_those_the_key_names_say():
    """Oracle: the naming convention of the keys: a key ending in _m, _s, _db, _dbm, _hz,
    _mbps or _us has that unit in its [unit] (a hand-made table of suffixes)."""
    units = {"_m": "m", "_s": "s", "_db": "dB", "_dbm": "dBm", "_hz": "Hz", "_mbps": "Mbit/s",
             "_us": "µs", "_db2": "dB²"}
    checked = 0
    for _, cls in reference.sections():
        for name, (_, unit, _) in reference.attributes(cls).items():
            suffix = "_" + name.rsplit("_", 1)[-1] if "_" in name else ""
            if suffix in units:
                assert unit == units[suffix], (cls.__name__, name, unit)
                checked += 1
    assert checked >= 10


def test_output_reference_is_complete():
    """Oracle: the package's own constants (RUN_FILES, METRIC_COLUMNS, TRAJECTORY_COLUMNS,
    BELIEF_COLUMNS, SUMMARY_FIELDS, links_frame's columns): each has a meaning on the page,
    and the page describes nothing they do not write; and a real run's summary.json has
    exactly the entries the page lists."""
    assert reference.outputs_problems() == []
    page = reference.outputs_markdown()
    for file, columns in reference.output_columns().items():
        section = page.split(f"## `{file}`", 1)[1].split("\n## ", 1)[0]
        for c in columns:
            assert f"| `{c}` |" in section, (file, c)
    from cocogames import Scenario, simulate
    summary = simulate(Scenario(duration=2.0)).summary()
    assert set(summary) == set(reference.output_columns()["summary.json"])


def test_every_spec_reference_has_a_section():
    """Oracle: the sources: every "SPEC §n" in src/ names a section of docs/spec.md, which
    carries the anchor spec-n the site's links point to."""
    spec = (DOCS / "spec.md").read_text()
    anchors = set(re.findall(r"\{#spec-(\d+)\}", spec))
    cited = set()
    for path in (ROOT / "src").rglob("*.py"):
        cited |= set(re.findall(r"SPEC §(\d+)", path.read_text()))
    assert cited and cited <= anchors, cited - anchors


# --- results pages: every number comes from a file a command wrote ----------------------------

_NUMBER = re.compile(r"(?<![\w.])(?<![A-Za-z]-)[-−]?\d+(?:[ ,]\d{3})*(?:\.\d+)?(?:e[-+]?\d+)?")


def _numbers(text):
    """The numbers of a Markdown text with the digits each was printed with."""
    out = []
    for m in _NUMBER.finditer(text):
        s = m.group(0).replace("−", "-").replace(" ", "").replace(",", "")
        mantissa, _, exponent = s.partition("e")
        decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
        out.append((float(s), decimals - int(exponent or 0), m.group(0)))
    return out


def _file_values(paths):
    """Every number in the source files: JSON numbers (recursively), CSV cells, and the
    numbers printed in Markdown."""
    import json
    values = []
    for p in paths:
        text = (DOCS / p).read_text()
        if p.endswith(".json"):
            def walk(x):
                if isinstance(x, bool):
                    return
                if isinstance(x, (int, float)):
                    values.append(float(x))
                elif isinstance(x, dict):
                    [walk(v) for v in x.values()]
                elif isinstance(x, list):
                    [walk(v) for v in x]
                elif isinstance(x, str):
                    values.extend(v for v, _, _ in _numbers(x))
            walk(json.loads(text))
        else:
            values.extend(v for v, _, _ in _numbers(text))
    return values


def _results_pages():
    from mkdocs.config import load_config  # noqa: F401  (the site's own build must be importable)
    pages = {path: (text, results.RENDERED[path]) for path, text in results.pages().items()}
    for path, (files, _) in results.WRITTEN.items():
        pages[path] = ((DOCS / path).read_text(), files)
    return pages


@pytest.mark.parametrize("path", sorted(set(results.RENDERED) | set(results.WRITTEN)))
def test_every_number_on_a_results_page_comes_from_its_files(path):
    """Oracle: the files the page is rendered from: each number printed on the page (its
    provenance block aside) equals a number of those files to the digits it is printed with
    (half a unit of its last digit), as is or scaled by 1000 (s printed as ms)."""
    pytest.importorskip("mkdocs")
    text, files = _results_pages()[path]
    values = _file_values(files)
    body = results.strip_stamp(text)
    body = re.sub(r"\]\([^)]*\)", "]", body)   # link targets are no numbers
    body = re.sub(r"`[^`]*`", "", body)        # nor are names in code (docs/bench.json, fig2a)
    missing = []
    for value, decimals, printed in _numbers(body):
        tol = 0.5 * 10.0 ** -decimals * (1 + 1e-9)
        if not any(abs(v * s - value) <= tol for v in values for s in (1, 1e3)):
            missing.append(printed)
    assert missing == [], f"{path}: numbers that are in none of {files}: {missing[:20]}"


def test_results_pages_are_stamped_with_commit_and_machine():
    """Oracle: the stamp's own format: every results page names its files, the command that
    writes them, a commit (or says it is not in a git checkout) and a machine."""
    for path, (text, files) in _results_pages().items():
        block = results.page_stamp(path) if path in results.WRITTEN else text
        assert "Where these numbers come from" in block, path
        assert all(f"`docs/{f}`" in block for f in files), path
        assert "commit" in block and "machine:" in block, path


# --- the site's commands and code run ---------------------------------------------------------

def _blocks(text, lang):
    return re.findall(rf"^```{lang}\n(.*?)^```", text, flags=re.S | re.M)


def _site_pages():
    return sorted(p for p in DOCS.rglob("*.md") if "hooks" not in p.parts)


def _commands(text):
    """The commands of a page's ```bash blocks (continuation lines joined, comments cut)."""
    out = []
    for block in _blocks(text, "bash"):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split("  #", 1)[0].strip()
            if line:
                out.append(" ".join(line.split()))
    return out


#: where each command of the site runs, other than the tutorial's (run below): a file and a
#: string that file holds (the command itself, or the call that runs it)
RUN_ELSEWHERE = {
    "python3 -m venv .venv && . .venv/bin/activate && pip install -e . && coco run":
        (".ci/run", "run_cmd=$(quick_start 0)"),
    "python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[test,ns3,ray]' && pytest":
        (".ci/run", "test_cmd=$(quick_start 1)"),
    "pip install -c constraints.txt -e '.[test,ns3,ray]'":
        (".ci/run", "-c constraints.txt -e '.[test,ns3,ray]'"),
    "python examples/train_ippo.py --iterations 2 --quick":
        (".ci/run", "examples/train_ippo.py --iterations 2 --quick"),
    "coco bench --quick": (".ci/run", "coco bench --quick"),
    'NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4 AVX512_ICL AVX512_SPR" NUMBA_CPU_NAME=generic '
    'NUMBA_CACHE_DIR=$(mktemp -d) pytest -m golden':
        (".ci/run", 'NPY_DISABLE_CPU_FEATURES="X86_V3 X86_V4 AVX512_ICL AVX512_SPR" NUMBA_CPU_NAME=generic'),
    "python examples/evaluate_policies.py": ("tests/test_env.py", "def test_evaluate_policies_example"),
    "coco run --controller my_controllers:ToCentre":
        ("tests/test_cli.py", "def test_a_users_controller_runs_from_the_cli_and_its_config_replays"),
    "coco run runs/<that run>/config.toml":
        ("tests/test_cli.py", "def test_a_users_controller_runs_from_the_cli_and_its_config_replays"),
    # the same run through the API (one NS-3 simulator per process: the CLI's is the same call)
    "coco run --backend ns3": ("tests/test_ns3.py", 'simulate(Scenario(backend="ns3"))'),
    "coco run --out runs/demo --export mcap,rerun": ("tests/test_replay.py", '"--export", fmt'),
    "coco export runs/demo --format mcap": ("tests/test_replay.py", '"--format", "mcap"'),
    "coco export runs/demo --format rerun": ("tests/test_replay.py", '"--format", "rerun"'),
}
#: commands shown but not run by the suite, and why: long measurements (their arguments are
#: checked against click below) and other tools' commands
NOT_RUN = {
    "coco reproduce --trials 20 --out runs/reproduce": "the full reproduction, about an hour",
    "coco bench --full --json docs/bench.json --plot docs/scaling.png": "the full suite, ~35 min",
    "coco bench --json docs/bench.json --plot docs/scaling.png": "the full suite, ~35 min",
    "coco bench --full --groups swarm,city --json /tmp/b.json": "part of the full suite, ~15 min",
    "pytest benchmarks --benchmark-enable --benchmark-only": "timings, never judged",
    "pip install 'cocogames[ns3]'": "an install", "pip install 'cocogames[mcap,rerun]'": "an install",
    "ros2 bag info runs/demo/rosbag2": "ROS 2", "ros2 bag play runs/demo/rosbag2": "ROS 2",
    "ros2 run rviz2 rviz2 --ros-args -p use_sim_time:=true": "ROS 2",
    "rerun runs/demo/run.rrd": "the Rerun viewer", "rerun runs/demo/run.rrd --web-viewer": "the Rerun viewer",
    "coco sweep experiments/consensus.toml --out runs/consensus": "a study, ~25 min with NS-3",
    "python experiments/consensus_diagnostics.py --seeds 20 --backend analytic": "a study",
    "python experiments/consensus_diagnostics.py --seeds 20 --backend ns3": "a study, NS-3",
}
TUTORIAL = DOCS / "tutorial.md"


def test_every_command_on_the_site_runs_somewhere():
    """Oracle: the table above against the pages and the files it names: every command of
    every page's ```bash blocks is the tutorial's (run below), is held by the file that runs
    it, or is listed as not run with its reason; a `coco` command that is not run still
    parses against click's options."""
    tutorial = set(_commands(TUTORIAL.read_text()))
    for page in _site_pages() + [ROOT / "README.md"]:
        for command in _commands(page.read_text()):
            if command in tutorial:
                continue
            if command in RUN_ELSEWHERE:
                file, marker = RUN_ELSEWHERE[command]
                assert marker in (ROOT / file).read_text(), (page.name, command, file)
                continue
            assert command in NOT_RUN, f"{page.relative_to(ROOT)}: {command!r} is run nowhere"
            if command.startswith("coco ") and "<" not in command:
                import shlex
                args = shlex.split(command)[1:]
                sub = main.commands[args[0]]
                sub.make_context(f"coco {args[0]}", args[1:])


def test_toml_examples_on_the_site_load(tmp_path):
    """Oracle: the scenario validation: every ```toml block of the site loads as a scenario
    (or, starting with [sweep], as a sweep file); a package's pyproject.toml is skipped."""
    from cocogames import load_scenario
    from cocogames.experiments import load_sweep
    n = 0
    for page in _site_pages():
        for i, block in enumerate(_blocks(page.read_text(), "toml")):
            body = "\n".join(line for line in block.splitlines() if not line.startswith("#"))
            if body.lstrip().startswith("[project"):
                continue
            path = tmp_path / f"{page.stem}{i}.toml"
            path.write_text(block)
            if body.lstrip().startswith("[sweep]"):
                assert load_sweep(path).variants
            else:
                load_scenario(path)
            n += 1
    assert n >= 5


@pytest.mark.slow
def test_the_tutorial_runs_in_order(tmp_path, monkeypatch):
    """Oracle: the commands' own exit codes and files: the tutorial's bash commands (through
    click, in a fresh folder, its TOML blocks saved under the name on their first line) exit
    0 and write what the page says, the sweep's tables name the commit git names and this
    machine's platform; its Python blocks run and end in a finite RSS."""
    import math
    import shlex

    from click.testing import CliRunner

    from cocogames.controllers import REGISTRY
    monkeypatch.chdir(tmp_path)
    text = TUTORIAL.read_text()
    for block in _blocks(text, "toml"):
        name = block.splitlines()[0].lstrip("# ").strip()
        (tmp_path / name).write_text(block)
    for command in _commands(text):
        args = shlex.split(command)
        assert args[0] == "coco"
        result = CliRunner().invoke(main, args[1:] + ["-q"])
        assert result.exit_code == 0, (command, result.output)
    assert (tmp_path / "runs/first/report.html").is_file()
    assert (tmp_path / "runs/my-sweep/summary.csv").is_file()
    import json
    import platform
    import subprocess
    made = json.loads((tmp_path / "runs/my-sweep/tables.json").read_text())["provenance"]
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                          text=True).stdout.strip()
    assert made["machine"]["platform"] == platform.platform()
    if head:  # a git checkout
        assert made["commit"].split("-")[0] == head
        assert f"commit `{made['commit']}`" in (tmp_path / "runs/my-sweep/tables.md").read_text()
    saved = REGISTRY.registered()
    try:
        for block in _blocks(text, "python"):
            namespace = {}
            lines = block.rstrip().splitlines()
            exec(compile("\n".join(lines[:-1]), "tutorial.md", "exec"), namespace)
            assert math.isfinite(eval(lines[-1], namespace))
    finally:
        for name in REGISTRY.registered():
            if name not in saved:
                REGISTRY.unregister(name)


#: the pages whose Python blocks are executed as they are
PYTHON_PAGES = ["api-guide.md", "controllers.md", "env.md"]


@pytest.mark.slow
@pytest.mark.parametrize("page", PYTHON_PAGES)
def test_python_examples_on_the_site_run(page, tmp_path, monkeypatch):
    """Oracle: each Python block of the page executes; the API page's RSS values are the
    hand-computed -84.00 and -90.66 dBm (as the README's were)."""
    import numpy as np

    from cocogames.controllers import REGISTRY
    monkeypatch.chdir(tmp_path)
    saved = REGISTRY.registered()
    try:
        for block in _blocks((DOCS / page).read_text(), "python"):
            namespace = {}
            exec(compile(block, page, "exec"), namespace)
            if "expected_rss_dbm" in namespace:
                np.testing.assert_allclose(namespace["expected_rss_dbm"](np.array([60.0, 100.0])),
                                           [-84.00, -90.66], atol=0.005)
    finally:
        for name in REGISTRY.registered():
            if name not in saved:
                REGISTRY.unregister(name)


# --- the README -------------------------------------------------------------------------------

def test_readme_is_short_and_its_headline_results_are_generated():
    """Oracle: the issue's limits and the generator: the README has at most 150 lines, its
    headline block is what docs/hooks/readme.py makes from docs/reproduction/ now, and outside
    that block (code and link targets aside) it prints no number but the paper's year and its
    Algorithm 1."""
    import readme
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    assert readme.headline() in text, "the headline is stale: run python docs/hooks/readme.py"
    outside = text.split(readme.START)[0] + text.split(readme.END)[1]
    outside = re.sub(r"```.*?```", "", outside, flags=re.S)
    outside = re.sub(r"`[^`]*`", "", outside)
    outside = re.sub(r"\]\([^)]*\)", "]", outside)
    assert {v for v, _, _ in _numbers(outside)} <= {2022.0, 1.0}, _numbers(outside)


def test_readme_links_resolve():
    """Oracle: the file system: every relative link of the README names a file of the
    repository (the site's pages are readable from it too)."""
    text = (ROOT / "README.md").read_text()
    for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", text):
        if not target.startswith("http"):
            assert (ROOT / target).exists(), target


def test_included_tables_are_the_written_files_own():
    """Oracle: the written files themselves: every `<!-- table: FILE#HEADING -->` (or
    `FILE#N`, its N-th table) of a page becomes a table whose every line is a line of
    docs/FILE (or of the results page rendered from its files), in the section named, and
    the marker is gone."""
    found = 0
    for page in _site_pages():
        text = page.read_text()
        for file, heading in re.findall(r"^<!-- table: ([\w./-]+)#(.+?) -->$", text, flags=re.M):
            if file in results.FRAGMENTS:
                whole = results.FRAGMENTS[file][0]()
            elif file in results.RENDERED:
                whole = results.pages()[file]
            else:
                whole = (DOCS / file).read_text()
            section = whole if heading.isdigit() else \
                whole.split(f"\n## {heading}\n", 1)[1].split("\n## ", 1)[0]
            table = results.first_table(file, heading)
            assert table.count("\n") >= 2 and all(line in section.splitlines()
                                                  for line in table.splitlines())
            found += 1
        assert "<!-- table:" not in results.include_tables(text)
    assert found >= 1


def test_provenance_names_the_commit_git_names_and_this_machine():
    """Oracle: git and the platform module themselves: what sweeps, reproductions and
    `coco bench` record as their commit is `git rev-parse --short HEAD` (with -dirty exactly
    when `git status` lists a changed tracked file), and the machine is this one."""
    import platform
    import subprocess

    from cocogames.apps import bench
    from cocogames.io.manifest import provenance, provenance_line

    def git(*args):
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True).stdout.strip()
    head = git("rev-parse", "--short", "HEAD")
    if not head:
        pytest.skip("not a git checkout")
    made = provenance()
    dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    assert made["commit"] == head + ("-dirty" if dirty else "")
    assert bench._commit() == made["commit"]
    assert made["machine"]["platform"] == platform.platform()
    assert f"commit `{made['commit']}`" in provenance_line(made)


#: Python blocks of pages whose blocks the tests above do not execute: the test file that runs
#: the same code (each of the block's statements is in it)
PYTHON_ELSEWHERE = {"ns3.md": "tests/test_ns3.py"}


def test_every_python_block_on_the_site_runs_somewhere():
    """Oracle: the pages and the test files: every ```python block is on a page whose blocks
    test_python_examples_on_the_site_run or the tutorial's test executes, or each of its lines
    is in the test file that runs the same code."""
    executed = set(PYTHON_PAGES) | {"tutorial.md"}
    for page in _site_pages():
        rel = page.relative_to(DOCS).as_posix()
        for block in _blocks(page.read_text(), "python"):
            if rel in executed:
                continue
            assert rel in PYTHON_ELSEWHERE, f"docs/{rel}: a Python block that no test runs"
            source = (ROOT / PYTHON_ELSEWHERE[rel]).read_text()
            for line in block.strip().splitlines():
                code = line.split("#", 1)[0].strip()
                assert not code or code in source or code.startswith(("import ", "from ")), (rel, code)


def test_the_targets_table_reads_bench_json():
    """Oracle: docs/bench.json read here with json: the targets fragment's measured whole
    stage at n = 1000 and its fitted exponent are the file's, to the digits shown, and a
    verdict is "met" exactly when the value is within its target."""
    import json
    bench = json.loads((DOCS / "bench.json").read_text())
    median = next(c["median_s"] for c in bench["cases"] if c["name"] == "swarm/fixed/n1000")
    exponent = bench["scaling"]["fixed"]["exponent"]
    table = results.targets()
    rows = {r.split(" | ")[0].strip("| "): r for r in table.splitlines()[2:]}
    assert f"**{median:.3g} s: {'met' if median <= 1.0 else 'not met'}**" in rows["whole stage, n = 1000"]
    assert f"**{exponent:.3g}: {'met' if exponent <= 1.15 else 'not met'}**" in \
        rows["growth exponent, n = 1000 to 10 000"]
