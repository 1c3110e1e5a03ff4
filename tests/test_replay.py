"""The replay record and the robotics exports (issue 29): ``beliefs.parquet`` against the
metrics and the routing view, and the MCAP (rosbag2) and Rerun files read back with readers
that are not ours, against the run's Parquet files."""

import networkx as nx
import numpy as np
import pandas as pd
import pytest

from cocogames import Scenario, simulate
from cocogames.io.manifest import read_manifest
from cocogames.sim.metrics import BELIEF_COLUMNS, beliefs_frame


@pytest.fixture(scope="module")
def network_run(tmp_path_factory):
    """5 s of the default scenario (network information), written as ``coco run`` does."""
    out = tmp_path_factory.mktemp("replay") / "run"
    res = simulate(Scenario(duration=5.0))
    res.write(out)
    return res, out


@pytest.fixture(scope="module")
def perfect_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("replay-perfect") / "run"
    res = simulate(Scenario(duration=3.0).replace(information__mode="perfect"))
    res.write(out)
    return res, out


@pytest.mark.golden
def test_beliefs_parquet_gives_the_information_metrics(network_run):
    """Oracle: metrics.parquet, a second code path (MessageLayer.metrics). Per stage, the mean
    and max of beliefs.parquet's ``age_s`` over the pairs that hold a belief equal
    ``mean_info_age_s`` and ``max_info_age_s`` exactly, and the rows per UAV equal
    ``mean_neighbourhood_size``; the file is in the manifest with its checksum."""
    _, out = network_run
    b = pd.read_parquet(out / "beliefs.parquet")
    m = pd.read_parquet(out / "metrics.parquet")
    assert tuple(b.columns) == BELIEF_COLUMNS
    assert str(b["i"].dtype) == "int32" and str(b["age_s"].dtype) == "float64"
    n = Scenario().swarm.n_uavs
    assert sorted(b["t"].unique()) == list(m["t"])
    for _, row in m.iterrows():
        s = b[b["t"] == row["t"]]
        ages = s["age_s"].dropna().to_numpy()
        assert ages.mean() == row["mean_info_age_s"]
        assert ages.max() == row["max_info_age_s"]
        assert len(s) / n == row["mean_neighbourhood_size"]
    assert "beliefs.parquet" in read_manifest(out)["files"]


def test_a_belief_younger_than_a_stage_was_heard_since_the_last_decision(network_run):
    """Oracle: the message timeline (sim/messages.py). A belief sent less than one stage
    period before the decision cannot have arrived before the previous decision, so every such
    row has ``heard``; no UAV is in its own neighbourhood; every age is within max_age."""
    _, out = network_run
    b = pd.read_parquet(out / "beliefs.parquet")
    sc = Scenario()
    young = b["age_s"] < sc.stage_period - 1e-9
    assert young.any() and b.loc[young, "heard"].all()
    assert not (b["i"] == b["j"]).any()
    assert (b["age_s"].dropna() <= sc.information.max_age + 1e-9).all()


def test_perfect_information_neighbourhoods_are_the_routing_view_within_k_hops(perfect_run):
    """Oracle: networkx's shortest paths over each stage's links.parquet. With perfect
    information N_i is every UAV within k hops in the routing view, each belief is exact
    (age 0) and ``hops`` is the breadth-first hop count."""
    res, out = perfect_run
    b = pd.read_parquet(out / "beliefs.parquet")
    links = pd.read_parquet(out / "links.parquet")
    k, n = res.scenario.game.hop_limit, res.scenario.swarm.n_uavs
    for t in res.metrics["t"]:
        g = nx.Graph()
        g.add_nodes_from(range(n))
        lk = links[links["t"] == t]
        g.add_edges_from(zip(lk["i"], lk["j"], strict=True))
        want = {(i, j, float(h)) for i, d in nx.all_pairs_shortest_path_length(g, cutoff=k)
                for j, h in d.items() if i != j}
        s = b[b["t"] == t]
        got = set(zip(s["i"].tolist(), s["j"].tolist(), s["hops"].astype(float).tolist(),
                      strict=True))
        assert got == want
        assert (s["age_s"] == 0).all() and s["heard"].all()


# --- the exports, read back by readers that are not ours ------------------------------------

@pytest.fixture(scope="module")
def exported(network_run, tmp_path_factory):
    """The 5 s network run exported both ways, with the run's own Parquet tables."""
    from cocogames.io.replay import export_run
    _, out = network_run
    bag = export_run(out, "mcap")
    rrd = export_run(out, "rerun")
    tables = {n: pd.read_parquet(out / f"{n}.parquet")
              for n in ("metrics", "trajectory", "links", "beliefs")}
    return out, bag, rrd, tables


def _stage_positions(traj, kind):
    t = traj[traj["kind"] == kind]
    return {tt: g.sort_values("id")[["x", "y", "z"]].to_numpy() for tt, g in t.groupby("t")}


def _same_float(text, value):
    value = float(value) if not pd.isna(value) else float("nan")
    got = float(text)
    return (np.isnan(got) and np.isnan(value)) or got == value


def test_mcap_decoded_from_its_own_schemas_matches_the_parquet_files(exported):
    """Oracle: the mcap package's reader with mcap_ros2's CDR decoder, built from the
    schemas in the file (not from our encoder), against trajectory.parquet, metrics.parquet,
    links.parquet and beliefs.parquet: one message per stage per topic at the stage's time;
    every UAV and UE position, tf translation and link end float64-exact; every metric exact
    (written as repr of the float64); the ROI ring on the ellipse of cocogames.models.roi.Roi
    rebuilt from the UEs (Mahalanobis distance = the chi² threshold to 1e-9)."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from cocogames.io.mcap_export import TOPICS
    from cocogames.models.roi import Roi

    out, bag, _, tb = exported
    m, traj, links, beliefs = tb["metrics"], tb["trajectory"], tb["links"], tb["beliefs"]
    uav, ue = _stage_positions(traj, "uav"), _stage_positions(traj, "ue")
    times = list(m["t"])
    seen = {topic: [] for topic in TOPICS}
    sc = Scenario(duration=5.0)
    with open(out / "rosbag2" / "rosbag2_0.mcap", "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, msg in reader.iter_decoded_messages():
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            assert schema.name == TOPICS[channel.topic]
            t = message.log_time / 1e9
            seen[channel.topic].append(t)
            s = times.index(t)
            if channel.topic in ("/uavs", "/ues"):
                want = (uav if channel.topic == "/uavs" else ue)[t]
                got = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
                assert msg.header.frame_id == "map"
                assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == message.log_time
                np.testing.assert_array_equal(got, want)
            elif channel.topic == "/tf":
                assert [x.child_frame_id for x in msg.transforms] == \
                    [f"uav_{i}" for i in range(len(uav[t]))]
                assert {x.header.frame_id for x in msg.transforms} == {"map"}
                got = np.array([[x.transform.translation.x, x.transform.translation.y,
                                 x.transform.translation.z] for x in msg.transforms])
                np.testing.assert_array_equal(got, uav[t])
            elif channel.topic == "/metrics":
                values = {kv.key: kv.value for kv in msg.status[0].values}
                assert set(values) == set(m.columns)
                for c in m.columns:
                    assert _same_float(values[c], m[c].iloc[s]), c
            elif channel.topic == "/links/routing":
                lk = links[links["t"] == t][["i", "j"]].to_numpy()
                got = np.array([[p.x, p.y, p.z] for p in msg.markers[0].points])
                assert msg.markers[0].type == 5  # LINE_LIST
                np.testing.assert_array_equal(got, uav[t][lk.reshape(-1)])
            elif channel.topic == "/roi":
                ring = np.array([[p.x, p.y] for p in msg.markers[0].points])
                r = sc.roi
                roi = Roi.from_ue_positions(ue[t][:, :2], r.cell_size, r.level, r.sigma_min)
                d = ring - roi.mean
                maha = np.einsum("ij,jk,ik->i", d, np.linalg.inv(roi.cov), d)
                np.testing.assert_allclose(maha, roi.threshold, rtol=1e-9)
            elif channel.topic == "/uav_ids":
                assert [mk.text for mk in msg.markers] == [str(i) for i in range(len(uav[t]))]
                got = np.array([[mk.pose.position.x, mk.pose.position.y, mk.pose.position.z]
                                for mk in msg.markers])
                np.testing.assert_array_equal(got, uav[t] + [0.0, 0.0, 3.0])
            elif channel.topic == "/neighbourhoods":
                b = beliefs[beliefs["t"] == t]
                for st in msg.status:
                    i = int(st.name.removeprefix("uav_"))
                    kv = {k.key: k.value for k in st.values}
                    bi = b[b["i"] == i]
                    assert kv["neighbours"].split() == [str(j) for j in bi["j"]]
                    assert all(_same_float(a, w) for a, w in
                               zip(kv["ages_s"].split(), bi["age_s"], strict=True))
                    assert kv["heard"].split() == [str(int(h)) for h in bi["heard"]]
            elif channel.topic == "/clock":
                assert msg.clock.sec * 10**9 + msg.clock.nanosec == message.log_time
    for topic, ts in seen.items():
        assert ts == times, f"{topic}: one message per stage"


def test_mcap_schemas_are_the_ros2_humble_definitions(exported):
    """Oracle: rosbags' own copy of the ROS 2 Humble message types. Every schema in the file
    parses (rosbags' .msg parser) into the same constants, field names and field types as
    Humble's, for the exported type and every type it uses."""
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    humble = get_typestore(Stores.ROS2_HUMBLE)
    out = exported[0]
    with open(out / "rosbag2" / "rosbag2_0.mcap", "rb") as f:
        schemas = make_reader(f).get_summary().schemas.values()
    checked = 0
    for schema in schemas:
        parts = schema.data.decode().split("=" * 80 + "\n")
        names = [schema.name] + [p.split("\n", 1)[0].removeprefix("MSG: ") for p in parts[1:]]
        texts = [parts[0]] + [p.split("\n", 1)[1] for p in parts[1:]]
        for name, text in zip(names, texts, strict=True):
            full = name if "/msg/" in name else name.replace("/", "/msg/")
            ours = get_types_from_msg(text, full)[full]
            theirs = humble.fielddefs[full]
            assert ours == theirs, full
            checked += 1
    assert checked >= 20


def test_rosbag2_folder_opens_in_rosbags(exported):
    """Oracle: rosbags' rosbag2 reader (metadata.yaml and the MCAP storage) and its CDR
    deserializer with Humble's type definitions (not the file's): every topic, its type, one
    message per stage, the recorded QoS profile (reliable, volatile), and the UAV poses
    float64-exact against trajectory.parquet."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore

    from cocogames.io.mcap_export import TOPICS

    out, bag, _, tb = exported
    store = get_typestore(Stores.ROS2_HUMBLE)
    uav = _stage_positions(tb["trajectory"], "uav")
    stages = len(tb["metrics"])
    with Reader(out / "rosbag2") as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        assert all(c.msgcount == stages for c in reader.connections)
        assert reader.message_count == stages * len(TOPICS)
        for c in reader.connections:
            (qos,) = c.ext.offered_qos_profiles
            assert qos.reliability.name == "RELIABLE" and qos.durability.name == "VOLATILE"
        n = 0
        for conn, stamp_ns, raw in reader.messages():
            msg = store.deserialize_cdr(raw, conn.msgtype)  # all decode with Humble's types
            if conn.topic == "/uavs":
                got = np.array([[p.position.x, p.position.y, p.position.z] for p in msg.poses])
                np.testing.assert_array_equal(got, uav[stamp_ns / 1e9])
                n += 1
        assert n == stages
    assert bag.stages == stages and not bag.partial


def test_rerun_recording_read_back_by_rerun_matches_the_parquet_files(exported):
    """Oracle: Rerun's own reader and dataframe API (RrdReader, ChunkStore.reader over the
    sim_time timeline) against the Parquet files: one row per stage for every entity; UAV and
    UE positions equal to trajectory.parquet's rounded to float32 (Rerun stores positions as
    float32); every metric equal to metrics.parquet's float64 exactly (NaN where NaN); per UAV
    |N_i| equal to beliefs.parquet's row counts and the mean belief age to its group means
    (float64, 1e-12: another summation order); a default blueprint in the file."""
    from rerun.chunk import RrdReader

    out, _, rrd, tb = exported
    m, traj, beliefs = tb["metrics"], tb["trajectory"], tb["beliefs"]
    reader = RrdReader(out / "run.rrd")
    assert reader.blueprints(), "the recording carries its blueprint"
    store = reader.store().stream().collect()

    def frame(entity):
        df = store.reader(index="sim_time", contents=entity).to_pandas()
        return df.sort_values("sim_time").reset_index(drop=True)

    times = [pd.Timedelta(seconds=float(t)) for t in m["t"]]
    for kind, entity in (("uav", "/world/uavs"), ("ue", "/world/ues")):
        df = frame(entity)
        assert list(df["sim_time"]) == times
        want = _stage_positions(traj, kind)
        for t, pos in zip(m["t"], df[f"{entity}:Points3D:positions"], strict=True):
            got = np.stack(pos)
            assert got.dtype == np.float32
            np.testing.assert_array_equal(got, want[t].astype(np.float32))
    df = frame("/world/uavs")
    for t, n_i, age in zip(m["t"], df["/world/uavs:n_i"], df["/world/uavs:mean_info_age_s"],
                           strict=True):
        b = beliefs[beliefs["t"] == t].groupby("i")
        np.testing.assert_array_equal(np.asarray(n_i), b.size().to_numpy())
        np.testing.assert_allclose(np.asarray(age), b["age_s"].mean().to_numpy(), rtol=1e-12)
    metrics = frame("/metrics/**")
    assert list(metrics["sim_time"]) == times
    for c in m.columns:
        if c == "t":
            continue
        got = np.array([v[0] for v in metrics[f"/metrics/{c}:Scalars:scalars"]])
        want = m[c].astype("Float64").to_numpy(dtype=float, na_value=np.nan)
        np.testing.assert_array_equal(got, want, err_msg=c)
    for entity in ("/world/trails", "/world/roi", "/world/links/routing",
                   "/world/neighbourhoods", "/world/links/heard"):
        assert len(frame(entity)) == len(m), entity


# --- the command line ---------------------------------------------------------------------

def test_export_refuses_an_existing_output_in_one_line_and_force_replaces_it(network_run,
                                                                             tmp_path):
    """Oracle: the files' modification and the CLI's output. An existing output is refused
    with one line naming it and --force, and left as it was; --force replaces it."""
    from click.testing import CliRunner

    from cocogames.apps.cli import main

    _, out = network_run
    target = tmp_path / "bag"
    target.mkdir()
    (target / "keep").write_text("mine")
    r = CliRunner().invoke(main, ["export", str(out), "--format", "mcap", "--out", str(target)])
    assert r.exit_code == 1 and len(r.output.strip().splitlines()) == 1
    assert "already exists" in r.output and "--force" in r.output
    assert (target / "keep").read_text() == "mine"
    r = CliRunner().invoke(main, ["export", str(out), "--format", "mcap", "--out", str(target),
                                  "--force"])
    assert r.exit_code == 0, r.output
    assert sorted(p.name for p in target.iterdir()) == ["metadata.yaml", "rosbag2_0.mcap"]
    rrd = tmp_path / "x.rrd"
    rrd.write_text("old")
    r = CliRunner().invoke(main, ["export", str(out), "--format", "rerun", "--out", str(rrd)])
    assert r.exit_code == 1 and rrd.read_text() == "old"


@pytest.mark.parametrize("fmt, module", [("mcap", "mcap"), ("rerun", "rerun")])
def test_a_missing_extra_is_one_line_saying_what_to_install(network_run, monkeypatch, fmt,
                                                            module):
    """Oracle: the message the issue asks for. With the package hidden, coco export and
    coco run --export fail at once in one line: install it with pip install 'cocogames[...]'."""
    import sys

    from click.testing import CliRunner

    from cocogames.apps.cli import main

    monkeypatch.setitem(sys.modules, module, None)
    _, out = network_run
    for args in (["export", str(out), "--format", fmt],
                 ["run", "--duration", "1", "--export", fmt, "--out", str(out.parent / "no")]):
        r = CliRunner().invoke(main, args)
        assert r.exit_code == 1
        assert r.output.strip() == (f"Error: the {'MCAP' if fmt == 'mcap' else 'Rerun'} export "
                                    f"needs {'the mcap package' if fmt == 'mcap' else 'rerun-sdk'};"
                                    f" install it with: pip install 'cocogames[{fmt}]'")
    assert not (out.parent / "no").exists()


def test_a_partial_run_exports_the_stages_it_has_and_says_so(tmp_path):
    """Oracle: the stages simulated. A run stopped after 3 of 6 stages, written as coco run
    writes it, exports 3 messages per topic and 3 rows per entity, and coco export says
    "partial run: exported the 3 stages it has of 6"."""
    from click.testing import CliRunner
    from rosbags.rosbag2 import Reader

    from cocogames.apps.cli import main
    from cocogames.sim.simulator import Simulator

    sim = Simulator(Scenario(duration=5.0))
    for _ in range(3):
        sim.step()
    res = sim.result()
    res.partial = True
    res.write(tmp_path / "run")
    r = CliRunner().invoke(main, ["export", str(tmp_path / "run"), "--format", "mcap"])
    assert r.exit_code == 0, r.output
    assert "partial run: exported the 3 stages it has of 6" in r.output
    with Reader(tmp_path / "run" / "rosbag2") as reader:
        assert {c.msgcount for c in reader.connections} == {3}


def test_coco_run_export_writes_both_as_views_of_the_run(tmp_path):
    """Oracle: the manifest and the readers. coco run --export mcap,rerun leaves the rosbag2
    folder and run.rrd in the run folder, listed as views in manifest.json (like report.html),
    with one message per stage."""
    from click.testing import CliRunner
    from rosbags.rosbag2 import Reader

    from cocogames.apps.cli import main

    out = tmp_path / "run"
    r = CliRunner().invoke(main, ["run", "--duration", "2", "--export", "mcap,rerun",
                                  "--out", str(out), "-q"])
    assert r.exit_code == 0, r.output
    manifest = read_manifest(out)
    assert {"rosbag2", "run.rrd", "report.html"} <= set(manifest["views"])
    assert "run.rrd" not in manifest["files"]
    with Reader(out / "rosbag2") as reader:
        assert {c.msgcount for c in reader.connections} == {3}
    assert (out / "run.rrd").stat().st_size > 0


def test_a_failed_export_leaves_nothing(network_run, tmp_path, monkeypatch):
    """Oracle: the folder's listing. An export that fails halfway (a disk error while writing
    the .mcap) leaves neither the output nor a temporary sibling."""
    from cocogames.io import mcap_export
    from cocogames.io.replay import export_run

    def fail(rp, path):
        path.write_bytes(b"half")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(mcap_export, "_write_mcap", fail)
    _, out = network_run
    with pytest.raises(Exception, match="No space left"):
        export_run(out, "mcap", out=tmp_path / "bag")
    assert list(tmp_path.iterdir()) == []


# --- the Rerun web viewer in a browser -------------------------------------------------------

def _free_port():
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _near(img, rgb, tol=40):
    """Pixels of ``img`` ``[h, w, 3+]`` within ``tol`` of colour ``rgb`` (max over channels)."""
    return int((np.abs(img[..., :3].astype(int) - rgb).max(axis=-1) <= tol).sum())


@pytest.mark.browser
@pytest.mark.slow
def test_the_rerun_web_viewer_draws_the_recording(default_run_dir, gl_browser, tmp_path):
    """Oracle: the colours the recording gives the UAVs and the ROI. The .rrd of the default
    run, served by Rerun's own web viewer (rerun FILE --web-viewer) and opened in headless
    Chromium with software WebGL, draws the UAVs' red and the ROI's green in the 3D view of
    its blueprint (the left 55 % of the page). With COCO_WRITE_DOCS=1 the screenshot is
    written to docs/rerun.png."""
    import io
    import os
    import shutil
    import subprocess
    import time
    import urllib.request
    from pathlib import Path

    from PIL import Image

    from cocogames.io.replay import export_run
    from cocogames.io.rerun_export import ROI_RGB, UAV_RGB

    rerun = shutil.which("rerun")
    if rerun is None:
        pytest.skip("the rerun command (rerun-sdk) is not on PATH")
    rrd = export_run(default_run_dir, "rerun", out=tmp_path / "run.rrd").path
    web, grpc = _free_port(), _free_port()
    env = dict(os.environ, RERUN_ANALYTICS="0", BROWSER="true")
    # its own process group: the `rerun` entry point runs the viewer binary as a child, which
    # outlives a terminated parent (orphans kept a core busy after the suite)
    proc = subprocess.Popen([rerun, str(rrd), "--web-viewer", "--web-viewer-port", str(web),
                             "--port", str(grpc), "--bind", "127.0.0.1"], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            start_new_session=True)
    try:
        url = f"http://127.0.0.1:{web}"
        for _ in range(120):
            try:
                urllib.request.urlopen(url, timeout=1)
                break
            except OSError:
                time.sleep(0.5)
        page = gl_browser.new_page(viewport={"width": 1600, "height": 900})
        page.goto(f"{url}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A{grpc}%2Fproxy&renderer=webgl")
        red = green = 0
        deadline = time.monotonic() + 300  # software rendering: frames take a while
        while time.monotonic() < deadline:
            time.sleep(3.0)
            shot = page.screenshot(timeout=120_000)
            img = np.asarray(Image.open(io.BytesIO(shot)).convert("RGB"))
            view = img[:, : int(0.55 * img.shape[1])]
            red, green = _near(view, UAV_RGB), _near(view, ROI_RGB)
            if red > 30 and green > 200:
                break
        assert red > 30, f"no UAVs drawn ({red} red pixels)"
        assert green > 200, f"no ROI drawn ({green} green pixels)"
        time.sleep(2.0)
        if os.environ.get("COCO_WRITE_DOCS") == "1":
            (Path(__file__).resolve().parents[1] / "docs" / "rerun.png").write_bytes(
                page.screenshot(timeout=120_000))
        page.close()
    finally:
        import signal
        for sig in (signal.SIGTERM, signal.SIGKILL):
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                break
            try:
                proc.wait(timeout=10)
                time.sleep(0.5)  # the group's other members
            except subprocess.TimeoutExpired:
                continue


def test_beliefs_frame_holds_the_stages_once_and_repeats_itself():
    """Oracle: pandas' own concatenation of one frame per stage, with the documented dtypes.
    beliefs_frame gives the same rows, leaves views of its columns in place of the stages'
    arrays (so a run's rows are held once, not three times, at the end: docs/city.md), and a
    second call on the same list gives the same frame."""
    rng = np.random.default_rng(4)
    per_stage, want = [], []
    for t, size in zip((0.0, 1.0, 2.0), (5, 0, 3), strict=True):
        stage = (rng.integers(0, 9, size).astype(np.int64), rng.integers(0, 9, size),
                 np.where(rng.random(size) < 0.3, np.nan, rng.random(size)),
                 rng.random(size) < 0.5, rng.integers(1, 4, size).astype(float))
        per_stage.append(stage)
        want.append(pd.DataFrame({"t": np.full(size, t), "i": stage[0].astype(np.int32),
                                  "j": stage[1].astype(np.int32), "age_s": stage[2],
                                  "heard": stage[3], "hops": stage[4].astype(np.float32)}))
    want = pd.concat(want, ignore_index=True)
    first = beliefs_frame([0.0, 1.0, 2.0], per_stage)
    pd.testing.assert_frame_equal(first, want, check_exact=True)
    assert tuple(first.columns) == BELIEF_COLUMNS
    assert np.shares_memory(per_stage[0][2], first["age_s"].to_numpy())
    assert [len(s[0]) for s in per_stage] == [5, 0, 3]
    pd.testing.assert_frame_equal(beliefs_frame([0.0, 1.0, 2.0], per_stage), want,
                                  check_exact=True)
    empty = beliefs_frame([], [])
    assert len(empty) == 0 and tuple(empty.columns) == BELIEF_COLUMNS


def test_a_run_gives_the_same_beliefs_frame_twice():
    """Oracle: the first call. Simulator.result() after its stages' rows were stacked into
    the first frame gives an equal one (the views it left in place hold the same values)."""
    from cocogames.sim.simulator import Simulator

    sim = Simulator(Scenario(duration=3.0))
    sim.run()
    first = sim.result().beliefs.copy()
    pd.testing.assert_frame_equal(sim.result().beliefs, first, check_exact=True)
    assert len(first) > 0
