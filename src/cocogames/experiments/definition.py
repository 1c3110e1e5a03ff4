"""Sweep files: a base scenario, variants, seeds, and the tables and figures to make.

A sweep file is TOML::

    [sweep]
    title = "Message-loss sweep"      # optional: the heading of tables.md
    description = "..."               # optional: a paragraph under it
    seeds = 10                        # N (seeds 0..N-1) or a list of seeds

    [base]                            # the scenario every variant starts from (required;
    duration = 40                     # empty for the defaults): [scenario] keys bare,
    game.threads = 1                  # section keys as section.key

    [variants.perfect]                # named variants (optional): any scenario keys,
    label = "perfect information"     # laid over the base; label: their name in tables
    information.mode = "perfect"

    [product]                         # a product of value lists (optional), laid over
    controller = ["coco", "disk"]     # every named variant (or over the base)
    information.loss_rate = [0.0, 0.5]

    [[tables]]                        # tables of the runs' summary fields (optional)
    name = "loss"
    by = ["controller", "information.loss_rate"]   # variant keys (default: all of them)
    where = {controller = ["coco"]}   # only these variants (optional): key = value(s)
    fields = ["final_avg_ue_rss_dbm", {field = "at_rest", stats = ["mean"]}]
    stats = ["mean", "se"]            # of plain fields (default mean and standard error)
    against = {information.loss_rate = 0.0}   # paired differences (optional), or a name
    paired = ["final_avg_ue_rss_dbm"] # fields differenced (default: the numeric fields)

    [[figures]]                       # mean and error bars of summary fields (optional)
    name = "loss_sweep"
    x = "information.loss_rate"
    y = ["final_avg_ue_rss_dbm", "mean_speed_last_5s"]
    series = "controller"
    error = "std"                     # "se" (default), "std" or "none"

The *variant keys* are ``variant`` (the named variants' names, when there are any) and every
key of ``[product]``. Every scenario a sweep runs is checked when the file is read, with the
scenario file's one-line errors (naming the key, the file and the variant); so are the
tables' fields (:data:`cocogames.sim.result.SUMMARY_FIELDS`), variant keys and references.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
from dataclasses import dataclass
from pathlib import Path

from cocogames.config import ConfigError, Scenario, suggest
from cocogames.config.scenario import merge_tables, read_scenario_file
from cocogames.sim.result import SUMMARY_FIELDS

__all__ = ["Sweep", "Variant", "SweepRun", "Column", "Table", "Figure", "load_sweep",
           "parse_sweep", "STATS", "PAIRED_STATS", "TEXT_FIELDS", "parse_seeds"]

#: what a table can say of a field over a group's runs: mean, standard error of the mean,
#: standard deviation (ddof 1), median, min, max, sum (of a yes/no field: how many are yes,
#: shown k/n), n (runs)
STATS = ("mean", "se", "std", "median", "min", "max", "sum", "n")
#: what a table can say of the paired differences against a reference (``equal``: how many
#: pairs have exactly the same value, shown k/n; ``max_abs``: the largest |difference|)
PAIRED_STATS = ("mean", "se", "std", "min", "max", "max_abs", "equal", "n")
#: summary fields that are text, not numbers: they group, they are not aggregated
TEXT_FIELDS = ("scenario", "controller", "backend", "information")
ERRORS = ("se", "std", "none")

_SECTION_KEYS = {"sweep": ("title", "description", "seeds"),
                 "table": ("name", "title", "by", "where", "fields", "stats", "against",
                           "paired", "paired_stats", "per_seed"),
                 "column": ("field", "stats", "label", "unit", "scale", "digits"),
                 "figure": ("name", "title", "x", "y", "series", "error")}
_TOP = ("sweep", "base", "variants", "product", "tables", "figures")
_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9._+=,-]*")


def _scenario_fields():
    sections = {f.name for f in dataclasses.fields(Scenario)
                if f.default_factory is not dataclasses.MISSING}
    top = {f.name for f in dataclasses.fields(Scenario)} - sections
    return top, sections


@dataclass(frozen=True)
class Variant:
    """One variant of a sweep: its folder ``name``, its variant keys and their values
    (``keys``: ``(key, value)`` pairs, lists as tuples), its ``label`` in tables, and its
    scenario (seed 0; each run sets its seed)."""

    name: str
    keys: tuple
    label: str
    scenario: Scenario

    def value(self, key: str):
        """The value of variant key ``key``."""
        return dict(self.keys)[key]


@dataclass(frozen=True)
class SweepRun:
    """One run of a sweep: a variant's scenario with a seed, written to
    ``root/runs/<variant>/seed-<s>`` (a spec of :func:`cocogames.experiments.execute.execute`)."""

    variant: str
    seed: int
    scenario: Scenario

    @property
    def label(self) -> str:
        """``<variant>/seed-<s>``, the run's place under ``runs/``."""
        return f"{self.variant}/seed-{self.seed}"

    def path(self, root) -> Path:
        """``root/runs/<variant>/seed-<s>``."""
        return Path(root) / "runs" / self.variant / f"seed-{self.seed}"


@dataclass(frozen=True)
class Column:
    """A summary field in a table: which ``stats`` of :data:`STATS`, its ``label``, ``unit``,
    ``scale`` (e.g. 1000 for s -> ms) and ``digits`` after the point (each None: those of
    the run report's summary table, :data:`cocogames.io.report.SUMMARY_FORMAT`)."""

    field: str
    stats: tuple
    label: str | None = None
    unit: str | None = None
    scale: float | None = None
    digits: int | None = None


@dataclass(frozen=True)
class Table:
    """A table: one row per group of runs (the variant keys ``by``), a cell per column, and
    with ``against`` (``(key, value)`` pairs of the reference: ``(("variant", name),)`` or
    product keys) the paired differences of the ``paired`` fields, run by run on the same
    seed and the same other variant keys. ``per_seed`` fields get a second table, one row
    per seed and one column per group; ``where`` (``(key, (values...))`` pairs) keeps only
    the variants with those values."""

    name: str
    title: str
    by: tuple
    columns: tuple
    against: tuple | None = None
    paired: tuple = ()
    paired_stats: tuple = ("mean", "se")
    per_seed: tuple = ()
    where: tuple = ()


@dataclass(frozen=True)
class Figure:
    """A figure: one panel per ``y`` field, its mean over each group of runs against the
    variant key ``x``, one line per value of ``series``, with ``error`` bars."""

    name: str
    title: str
    x: str
    y: tuple
    series: str | None = None
    error: str = "se"


@dataclass(frozen=True)
class Sweep:
    """A sweep read from a file (:func:`load_sweep`): its variants, seeds, tables, figures.

    ``variant_keys``: ``variant`` (when there are named variants) and the product's keys, in
    file order; ``source``: the file; ``text``: its contents (copied into the output);
    ``labels``: the named variants' labels by name; ``only``: ``(key, (values...))`` pairs
    that kept part of the file's variants (:meth:`restricted`; empty: all of them)."""

    name: str
    title: str
    description: str
    seeds: tuple
    variants: tuple
    variant_keys: tuple
    tables: tuple = ()
    figures: tuple = ()
    source: str | None = None
    text: str | None = None
    labels: dict = dataclasses.field(default_factory=dict, compare=False, hash=False)
    only: tuple = ()

    def runs(self) -> list[SweepRun]:
        """Every run: each variant with each seed, variant by variant."""
        return [SweepRun(v.name, s, v.scenario.replace(seed=s))
                for v in self.variants for s in self.seeds]

    def with_seeds(self, seeds, key: str = "seeds") -> Sweep:
        """The same sweep over other seeds (N, a list, or ``"0,3,5"``); errors name ``key``."""
        return dataclasses.replace(self, seeds=parse_seeds(seeds, key, ""))

    def variant(self, name: str) -> Variant:
        return {v.name: v for v in self.variants}[name]

    def restricted(self, only, key: str = "--only") -> Sweep:
        """The same sweep with only the variants whose variant keys have the values given:
        ``only`` is a mapping (or ``"KEY=V1,V2"`` strings) of variant key -> values, compared
        as the variants' folder names show them (``4000``, ``coco``, ``0.5``). The variants'
        folders, scenarios and so the runs are those of the whole sweep, so ``--resume`` in
        one folder mixes restricted and whole sweeps safely. A key that is not a variant key,
        or a value no variant has, is a one-line :class:`ConfigError` naming ``key``."""
        wanted = dict(_only_pair(o, key) for o in only) if not isinstance(only, dict) else {
            k: tuple(_show(v) for v in (vs if isinstance(vs, list | tuple) else [vs]))
            for k, vs in only.items()}
        shorts = {}
        for k in self.variant_keys:
            shorts.setdefault(k.rsplit(".", 1)[-1], []).append(k)
        wanted = {(shorts[k][0] if k not in self.variant_keys and len(shorts.get(k, ())) == 1
                   else k): values for k, values in wanted.items()}
        variants = self.variants
        for k, values in wanted.items():
            if k not in self.variant_keys:
                raise ConfigError(f"{key}: {k!r} is not a variant key of {self.name}; its "
                                  f"variant keys are {', '.join(self.variant_keys) or 'none'}"
                                  f"{suggest(k, self.variant_keys)}")
            has = list(dict.fromkeys(_show(v.value(k)) for v in self.variants))
            missing = [x for x in values if x not in has]
            if missing:
                raise ConfigError(f"{key}: no variant of {self.name} has {k} = {missing[0]}; "
                                  f"its values are {', '.join(has)}")
            variants = tuple(v for v in variants if _show(v.value(k)) in values)
        return dataclasses.replace(self, variants=variants,
                                   only=self.only + tuple(wanted.items()))


def _only_pair(text: str, key: str) -> tuple[str, tuple]:
    """``"swarm.n_uavs=1000,4000"`` -> ``("swarm.n_uavs", ("1000", "4000"))``."""
    name, eq, values = str(text).partition("=")
    if not eq or not name.strip() or not values.strip():
        raise ConfigError(f"{key}: {text!r} is not KEY=VALUE (e.g. swarm.n_uavs=4000 or "
                          "controller=coco,disk)")
    return name.strip(), tuple(v.strip() for v in values.split(",") if v.strip())


def parse_seeds(value, key: str = "sweep.seeds", where: str = "") -> tuple:
    """Seeds from N (0..N-1), a list of whole numbers >= 0, or a comma-separated string."""
    if isinstance(value, str):
        parts = [p.strip() for p in value.split(",") if p.strip()]
        try:
            value = int(parts[0]) if len(parts) == 1 else [int(p) for p in parts]
        except (ValueError, IndexError):
            raise ConfigError(f"{key}: expected N (seeds 0..N-1) or a list of seeds, got "
                              f"{value!r}{where}") from None
    if isinstance(value, bool):
        raise ConfigError(f"{key}: expected N (seeds 0..N-1) or a list of seeds, got "
                          f"{value!r}{where}")
    if isinstance(value, int):
        if value < 1:
            raise ConfigError(f"{key}: need at least one seed, got {value}{where}")
        return tuple(range(value))
    if isinstance(value, (list, tuple)) and value and all(
            isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value):
        if len(set(value)) != len(value):
            raise ConfigError(f"{key}: a seed is listed twice in {list(value)}{where}")
        return tuple(int(s) for s in value)
    raise ConfigError(f"{key}: expected N (seeds 0..N-1) or a non-empty list of whole numbers "
                      f">= 0, got {value!r}{where}")


def load_sweep(path) -> Sweep:
    """Read and check a sweep file; errors are one line naming the key and the file."""
    path = Path(path)
    if not path.is_file():
        why = "a folder" if path.is_dir() else "no such file"
        raise ConfigError(f"cannot read sweep file {path}: {why}")
    data = read_scenario_file(path)  # unreadable, not UTF-8, not TOML: the same errors
    return parse_sweep(data, source=str(path), name=path.stem,
                       text=path.read_text(encoding="utf-8-sig"))


def parse_sweep(data: dict, source: str | None = None, name: str = "sweep",
                text: str | None = None) -> Sweep:
    """Build a :class:`Sweep` from the tables of a sweep file (see the module's docstring)."""
    where = f" in {source}" if source else ""
    for key in data:
        if key not in _TOP:
            raise ConfigError(f"unknown section or key {key!r}{where}{suggest(key, _TOP)}")
    head = _table(data.get("sweep", {}), "sweep", where)
    _known(head, _SECTION_KEYS["sweep"], "sweep", where)
    if "seeds" not in head:
        raise ConfigError(f"sweep.seeds: missing (N for seeds 0..N-1, or a list){where}")
    seeds = parse_seeds(head["seeds"], "sweep.seeds", where)
    title = _text(head.get("title", name), "sweep.title", where)
    description = _text(head.get("description", ""), "sweep.description", where)
    if "base" not in data:
        raise ConfigError(f"[base] missing{where}: the scenario every variant starts from "
                          "(an empty [base] is the default scenario)")
    base = _layout(_table(data["base"], "base", where), "base", where)
    _scenario(base, f"{source} ([base])" if source else "[base]")
    named = _named(data.get("variants"), where)
    product = _product(data.get("product"), where)
    variants, keys = _variants(base, named, product, source, where)
    tables = tuple(_table_spec(t, i, keys, named, product, where)
                   for i, t in enumerate(_array(data.get("tables", []), "tables", where)))
    figures = tuple(_figure_spec(f, i, keys, where)
                    for i, f in enumerate(_array(data.get("figures", []), "figures", where)))
    for kind, items in (("tables", tables), ("figures", figures)):
        names = [x.name for x in items]
        dup = {n for n in names if names.count(n) > 1}
        if dup:
            raise ConfigError(f"{kind}: the name {sorted(dup)[0]!r} is used twice{where}")
    labels = {vname: label for vname, (label, _) in named.items()}
    return Sweep(name, title, description, seeds, variants, keys, tables, figures, source, text,
                 labels)


# --- pieces ---------------------------------------------------------------------------------

def _table(value, key: str, where: str) -> dict:
    if not isinstance(value, dict):
        raise ConfigError(f"{key} must be a table ([{key}] followed by its keys), got "
                          f"{value!r}{where}")
    return value


def _array(value, key: str, where: str) -> list:
    if not isinstance(value, list) or not all(isinstance(v, dict) for v in value):
        raise ConfigError(f"{key} must be an array of tables ([[{key}]] followed by its "
                          f"keys){where}")
    return value


def _known(table: dict, allowed, section: str, where: str) -> None:
    for key in table:
        if key not in allowed:
            raise ConfigError(f"unknown key {f'{section}.{key}'!r}{where}"
                              f"{suggest(key, allowed)}")


def _text(value, key: str, where: str) -> str:
    if not isinstance(value, str):
        raise ConfigError(f"{key}: expected a string, got {value!r}{where}")
    return value


def _strings(value, key: str, where: str) -> tuple:
    if isinstance(value, str):
        value = [value]
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise ConfigError(f"{key}: expected a list of strings, got {value!r}{where}")
    return tuple(value)


def _layout(table: dict, what: str, where: str) -> dict:
    """Scenario keys (bare [scenario] keys, ``section.key``, a ``scenario`` table) in the
    scenario file's layout: ``{"scenario": {...}, "swarm": {...}}``."""
    top, sections = _scenario_fields()
    out: dict = {}
    for key, value in table.items():
        if key == "scenario":
            out.setdefault("scenario", {}).update(_table(value, f"{what}.scenario", where))
        elif key in top:
            out.setdefault("scenario", {})[key] = value
        elif key in sections:
            out.setdefault(key, {}).update(_table(value, f"{what}.{key}", where))
        else:
            raise ConfigError(f"unknown key {f'{what}.{key}'!r}{where}"
                              f"{suggest(key, top | sections)}")
    if "seed" in out.get("scenario", {}):
        raise ConfigError(f"{what}.seed: a sweep's seeds are [sweep] seeds{where}")
    return out


def _scenario(layout: dict, source: str) -> Scenario:
    return Scenario.from_dict(layout, source=source)


def _flat(table: dict, prefix: str = "") -> dict:
    """``{"information": {"loss_rate": [..]}}`` -> ``{"information.loss_rate": [..]}``."""
    out = {}
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flat(value, f"{name}."))
        else:
            out[name] = value
    return out


def _canonical(key: str, where: str) -> str:
    """A product key as the variant key it names: ``scenario.x`` and ``x`` are ``x``."""
    top, sections = _scenario_fields()
    parts = key.split(".")
    if parts[0] == "scenario" and len(parts) == 2:
        parts = parts[1:]
    if len(parts) == 1 and parts[0] in top:
        if parts[0] == "seed":
            raise ConfigError(f"product.seed: a sweep's seeds are [sweep] seeds{where}")
        return parts[0]
    if len(parts) == 2 and parts[0] in sections:
        return key
    raise ConfigError(f"unknown key {f'product.{key}'!r}{where}"
                      f"{suggest(parts[0], top | sections)}")


def _nest(key: str, value) -> dict:
    if "." in key:
        sec, name = key.split(".", 1)
        return {sec: {name: value}}
    return {"scenario": {key: value}}


def _named(value, where: str) -> dict:
    if value is None:
        return {}
    table = _table(value, "variants", where)
    out = {}
    for name, body in table.items():
        if not _NAME.fullmatch(name):
            raise ConfigError(f"variants.{name!r}: a variant's name is its folder's name: "
                              f"letters, digits and . _ + - only{where}")
        body = dict(_table(body, f"variants.{name}", where))
        label = _text(body.pop("label", name), f"variants.{name}.label", where)
        out[name] = (label, _layout(body, f"variants.{name}", where))
    if not out:
        raise ConfigError(f"variants: empty; name at least one ([variants.NAME]){where}")
    return out


def _product(value, where: str) -> dict:
    if value is None:
        return {}
    out = {}
    for key, values in _flat(_table(value, "product", where)).items():
        name = _canonical(key, where)
        if not isinstance(values, list) or not values:
            raise ConfigError(f"product.{key}: expected a non-empty list of values, got "
                              f"{values!r}{where}")
        frozen = [tuple(v) if isinstance(v, list) else v for v in values]
        if len(set(map(repr, frozen))) != len(frozen):
            raise ConfigError(f"product.{key}: a value is listed twice in {values!r}{where}")
        out[name] = frozen
    if not out:
        raise ConfigError(f"product: empty; give at least one key = [values]{where}")
    return out


def _show(value) -> str:
    if isinstance(value, float):
        return f"{value:g}"
    if isinstance(value, tuple):
        return "x".join(_show(v) for v in value)
    return str(value)


def _folder(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9._+=,-]", "_", text)


def _variants(base, named, product, source, where):
    keys = (("variant",) if named else ()) + tuple(product)
    shorts = {}
    for key in product:
        short = key.rsplit(".", 1)[-1]
        clash = sum(k.rsplit(".", 1)[-1] == short for k in product) > 1
        shorts[key] = key if clash else short
    bodies = list(named.items()) or [(None, ("", {}))]
    combos = list(itertools.product(*product.values())) if product else [()]
    variants, names = [], set()
    for vname, (label, layout) in bodies:
        for combo in combos:
            values = dict(zip(product, combo))
            parts = [f"{shorts[k]}={_show(v)}" for k, v in values.items()]
            name = _folder(",".join(([vname] if vname else []) + parts) or "base")
            if name in names:
                raise ConfigError(f"two variants share the folder name {name!r}{where}; "
                                  "rename one")
            names.add(name)
            tables = merge_tables(base, layout)
            for k, v in values.items():
                tables = merge_tables(tables, _nest(k, list(v) if isinstance(v, tuple) else v))
            sc = _scenario(tables, f"{source} (variant {name!r})" if source
                           else f"variant {name!r}")
            vkeys = ((("variant", vname),) if vname else ()) + tuple(values.items())
            shown = ", ".join(([label] if vname else []) + parts) or "base"
            variants.append(Variant(name, vkeys, shown, sc))
    return tuple(variants), keys


def _table_spec(t: dict, i: int, keys, named, product, where) -> Table:
    me = f"tables[{i}]"
    _known(t, _SECTION_KEYS["table"], me, where)
    if "name" not in t:
        raise ConfigError(f"{me}.name: missing (the table's name){where}")
    name = _text(t["name"], f"{me}.name", where)
    by = _strings(t.get("by", list(keys)), f"{me}.by", where)
    for k in by:
        if k not in keys:
            raise ConfigError(f"{me}.by: {k!r} is not a variant key; the variant keys are "
                              f"{', '.join(keys) or 'none'}{where}{suggest(k, keys)}")
    stats = _stat_list(t.get("stats", ["mean", "se"]), STATS, f"{me}.stats", where)
    if "fields" not in t:
        raise ConfigError(f"{me}.fields: missing (the summary fields to show){where}")
    if not isinstance(t["fields"], list) or not t["fields"]:
        raise ConfigError(f"{me}.fields: expected a non-empty list of summary fields{where}")
    columns = tuple(_column(c, f"{me}.fields[{j}]", stats, where)
                    for j, c in enumerate(t["fields"]))
    against = None
    if "against" in t:
        against = _against(t["against"], f"{me}.against", named, product, where)
    numeric = tuple(c.field for c in columns)
    paired = _strings(t.get("paired", list(numeric) if against else []), f"{me}.paired", where)
    for f in paired:
        _field(f, f"{me}.paired", where)
    if paired and against is None:
        raise ConfigError(f"{me}.paired: paired differences need {me}.against (the reference "
                          f"variant){where}")
    paired_stats = _stat_list(t.get("paired_stats", ["mean", "se"]), PAIRED_STATS,
                              f"{me}.paired_stats", where)
    per_seed = _strings(t.get("per_seed", []), f"{me}.per_seed", where)
    for f in per_seed:
        _field(f, f"{me}.per_seed", where)
    title = _text(t.get("title", name), f"{me}.title", where)
    only = _where(t.get("where", {}), f"{me}.where", named, product, where)
    return Table(name, title, by, columns, against, paired, paired_stats, per_seed, only)


def _where(value, key, named, product, where) -> tuple:
    out = []
    for k, v in _flat(_table(value, key, where)).items():
        name = k if k == "variant" else _canonical(k, where)
        values = [tuple(x) if isinstance(x, list) else x
                  for x in (v if isinstance(v, list) else [v])]
        allowed = list(named) if name == "variant" else product.get(name)
        if not allowed:
            raise ConfigError(f"{key}: {k!r} is not a variant key{where}"
                              f"{suggest(name, list(product) + ['variant'])}")
        for x in values:
            if x not in allowed:
                raise ConfigError(f"{key}: {k} = {x!r} is not among the variants' values "
                                  f"{allowed}{where}")
        out.append((name, tuple(values)))
    return tuple(out)


def _stat_list(value, allowed, key, where) -> tuple:
    stats = _strings(value, key, where)
    for s in stats:
        if s not in allowed:
            raise ConfigError(f"{key}: {s!r} is not one of {', '.join(allowed)}{where}"
                              f"{suggest(s, allowed)}")
    if not stats:
        raise ConfigError(f"{key}: empty; choose from {', '.join(allowed)}{where}")
    return stats


def _field(name, key, where) -> str:
    if not isinstance(name, str):
        raise ConfigError(f"{key}: expected a summary field's name, got {name!r}{where}")
    if name not in SUMMARY_FIELDS:
        raise ConfigError(f"{key}: {name!r} is not a summary field{where}"
                          f"{suggest(name, SUMMARY_FIELDS)}")
    if name in TEXT_FIELDS:
        raise ConfigError(f"{key}: {name!r} is text; group by a variant key instead{where}")
    return name


def _column(c, key, stats, where) -> Column:
    if isinstance(c, str):
        return Column(_field(c, key, where), stats)
    c = _table(c, key, where)
    _known(c, _SECTION_KEYS["column"], key, where)
    if "field" not in c:
        raise ConfigError(f"{key}.field: missing (a summary field){where}")
    field = _field(c["field"], f"{key}.field", where)
    own = _stat_list(c.get("stats", list(stats)), STATS, f"{key}.stats", where)
    label = _text(c["label"], f"{key}.label", where) if "label" in c else None
    unit = _text(c["unit"], f"{key}.unit", where) if "unit" in c else None
    scale = c.get("scale")
    if scale is not None and (isinstance(scale, bool) or not isinstance(scale, (int, float))
                              or not math.isfinite(scale) or scale == 0):
        raise ConfigError(f"{key}.scale: expected a finite number other than 0, got "
                          f"{scale!r}{where}")
    digits = c.get("digits")
    if digits is not None and (isinstance(digits, bool) or not isinstance(digits, int)
                               or not 0 <= digits <= 9):
        raise ConfigError(f"{key}.digits: expected a whole number in [0, 9], got "
                          f"{digits!r}{where}")
    return Column(field, own, label, unit, None if scale is None else float(scale), digits)


def _against(value, key, named, product, where) -> tuple:
    if isinstance(value, str):
        if not named:
            raise ConfigError(f"{key}: {value!r} names a variant, but this sweep has no named "
                              f"variants; give product keys, e.g. {{key = value}}{where}")
        if value not in named:
            raise ConfigError(f"{key}: unknown variant {value!r}{where}"
                              f"{suggest(value, named)}")
        return (("variant", value),)
    table = _flat(_table(value, key, where))
    if not table:
        raise ConfigError(f"{key}: empty; name a variant or give product keys{where}")
    out = []
    for k, v in table.items():
        name = _canonical(k, where) if k != "variant" else k
        if name == "variant":
            return _against(v, key, named, product, where) + tuple(out)
        if name not in product:
            raise ConfigError(f"{key}: {k!r} is not a product key{where}"
                              f"{suggest(name, product)}")
        v = tuple(v) if isinstance(v, list) else v
        if not any(v == p for p in product[name]):
            raise ConfigError(f"{key}: {k} = {v!r} is not among the product's values "
                              f"{list(product[name])}{where}")
        out.append((name, v))
    return tuple(out)


def _figure_spec(f: dict, i: int, keys, where) -> Figure:
    me = f"figures[{i}]"
    _known(f, _SECTION_KEYS["figure"], me, where)
    for req in ("name", "x", "y"):
        if req not in f:
            raise ConfigError(f"{me}.{req}: missing{where}")
    name = _text(f["name"], f"{me}.name", where)
    if not _NAME.fullmatch(name):
        raise ConfigError(f"{me}.name: {name!r} is a file name: letters, digits and . _ + - "
                          f"only{where}")
    x = _text(f["x"], f"{me}.x", where)
    series = f.get("series")
    for k, v in (("x", x), ("series", series)):
        if v is not None and v not in keys:
            raise ConfigError(f"{me}.{k}: {v!r} is not a variant key; the variant keys are "
                              f"{', '.join(keys) or 'none'}{where}{suggest(str(v), keys)}")
    y = _strings(f["y"], f"{me}.y", where)
    for field in y:
        _field(field, f"{me}.y", where)
    error = _text(f.get("error", "se"), f"{me}.error", where)
    if error not in ERRORS:
        raise ConfigError(f"{me}.error: {error!r} is not one of {', '.join(ERRORS)}{where}")
    return Figure(name, _text(f.get("title", name), f"{me}.title", where), x, y, series, error)
