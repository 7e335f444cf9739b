"""The Python package against the CLI it shares its library with.

Needs the `spinbench` binary: SPINBENCH_BIN, or target/release/spinbench
of this repository (`cargo build --release`). Without it the tests fail,
saying so: they compare against it.
"""

from __future__ import annotations

import doctest
import os
import pathlib
import subprocess

import numpy as np
import pandas as pd
import pytest

import spinbench

REPO = pathlib.Path(__file__).resolve().parents[2]
SCENE = REPO / "scenes" / "calibration_motor.toml"


def cli() -> str:
    b = os.environ.get("SPINBENCH_BIN") or str(REPO / "target" / "release" / "spinbench")
    if not os.path.exists(b):
        pytest.fail(f"the spinbench binary is missing ({b}): build it with cargo build --release or set SPINBENCH_BIN")
    return b


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([cli(), *args], check=True, capture_output=True, text=True)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory) -> pathlib.Path:
    """The calibration scene's first 12 frames, rendered by the CLI."""
    d = tmp_path_factory.mktemp("frames")
    run("render", str(SCENE), "--out", str(d), "--frames", "12")
    return d


def test_measure_a_folder_and_the_same_frames_as_an_array_give_the_cli_rows(rendered, tmp_path):
    out = tmp_path / "cli.csv"
    run("measure", str(rendered), "--fps", "500", "--out", str(out))
    cli_rows = spinbench._measure_table(out.read_text())
    folder = spinbench.measure(rendered, fps=500)
    pd.testing.assert_frame_equal(folder, cli_rows)
    frames, truth = spinbench.render(SCENE, frames=12)
    assert frames.shape == (12, 300, 400, 3) and frames.dtype == np.uint8
    array = spinbench.measure(frames, fps=500)
    pd.testing.assert_frame_equal(array, cli_rows)
    # The schema: the CSV's columns, in order, with fixed dtypes.
    assert list(folder.columns) == spinbench.MEASURE_COLUMNS
    assert str(folder.sphere.dtype) == "Int64" and str(folder.frame_start.dtype) == "int64"
    assert folder.omega_rad_s.dtype == np.float64
    # Real answers: 8 windows of 5 frames over 12, all ok, within 1 % of
    # the truth's 62.83 rad/s (the scene spins at 600 rpm).
    assert len(folder) == 8 and (folder.status == "ok").all()
    true = truth.omega_rad_s.iloc[0]
    assert abs(true - 62.8319) < 1e-3
    assert (abs(folder.omega_rad_s / true - 1) < 0.01).all()


def test_the_bead_table_is_the_clis(rendered, tmp_path):
    out = tmp_path / "beads.csv"
    run("measure", str(rendered), "--fps", "500", "--out", str(tmp_path / "w.csv"),
        "--beads", str(out), "--mm-per-px", "0.2")
    windows, beads = spinbench.measure(rendered, fps=500, beads=True, mm_per_px=0.2)
    pd.testing.assert_frame_equal(beads, spinbench._bead_table(out.read_text()))
    frames, truth = spinbench.render(SCENE, frames=12)
    _, from_array = spinbench.measure(frames, fps=500, beads=True, mm_per_px=0.2)
    pd.testing.assert_frame_equal(from_array, beads)
    (b,) = beads.itertuples()
    assert (b.sphere, b.first_frame, b.last_frame, b.frames_seen, b.windows_ok) == (0, 0, 11, 12, 8)
    # The scene's ball: radius 100 px, 62.83 rad/s, still.
    assert abs(b.radius_px - 100) < 0.5 and abs(b.omega_rad_s / truth.omega_rad_s.iloc[0] - 1) < 0.01
    assert str(beads.frames_seen.dtype) == "int64" and beads.failures.dtype != np.float64
    with pytest.raises(ValueError, match="mm_per_px must be > 0"):
        spinbench.measure(frames, fps=500, beads=True, mm_per_px=-1)


def test_a_grey_array_measures_as_its_rgb_copy():
    frames, _ = spinbench.render(SCENE, frames=8)
    grey = frames.mean(axis=3).astype(np.uint8)
    a = spinbench.measure(grey, fps=500, markers="dark", telecentric=True)
    b = spinbench.measure(np.repeat(grey[..., None], 3, axis=3), fps=500, markers="dark", telecentric=True)
    pd.testing.assert_frame_equal(a, b)
    assert len(a) == 4


def test_the_streaming_measurer_gives_the_same_rows_as_measure():
    frames, _ = spinbench.render(SCENE, frames=10)
    whole = spinbench.measure(frames, fps=500, window=4)
    m = spinbench.Measurer(fps=500, window=4)
    parts = [m.push(f) for f in frames]
    # A non-contiguous view is read as well (copied once).
    assert m.frames == 10
    parts.append(m.finish())
    streamed = pd.concat(parts, ignore_index=True)
    pd.testing.assert_frame_equal(streamed, whole)
    with pytest.raises(spinbench.SpinbenchError, match="finished"):
        m.push(frames[0])


def test_array_times_number_frames_and_a_gap_stays_a_gap():
    frames, _ = spinbench.render(SCENE, frames=12)
    keep = [i for i in range(12) if i != 6]
    df = spinbench.measure(frames[keep], fps=500, timestamps=[i / 500 for i in keep], max_window=5)
    # Frame 6 is missing: no window spans 4..8 with 5 frames read.
    assert 6 not in set(df.frame_mid) or (df.frame_end - df.frame_start).max() >= 5
    assert df.frame_end.max() == 11
    with pytest.raises(ValueError, match="times must give one time per frame"):
        spinbench.measure(frames, fps=500, timestamps=[0.0, 0.002])
    with pytest.raises(ValueError, match=r"times\[1\] and times\[2\]"):
        spinbench.measure(frames[:3], fps=500, timestamps=[0.0, 0.002, 0.0021])


def test_bad_arguments_name_themselves():
    frames, _ = spinbench.render(SCENE, frames=3)
    cases = [
        (dict(window=1), "window must be >= 2, got 1"),
        (dict(max_window=3), "max_window must be >= window (5), got 3"),
        (dict(method="best"), "method must be paper, tls, rigid, auto or layout"),
        (dict(markers="teal-ish"), "teal-ish"),
        (dict(tolerance="5"), "tolerance wants P%,Ddeg"),
        (dict(focal_px=-3.0), "focal_px must be > 0, got -3"),
        (dict(principal_px=(640.0, 512.0)), "principal_px needs focal_px"),
        (dict(rule="index"), "rule index needs a sticker colour"),
        (dict(method="layout"), "method layout needs layout FILE.csv"),
    ]
    for kw, message in cases:
        with pytest.raises(ValueError) as e:
            spinbench.measure(frames, fps=500, **kw)
        assert message in str(e.value), (kw, str(e.value))
    with pytest.raises(ValueError, match="fps must be > 0"):
        spinbench.measure(frames, fps=0)
    with pytest.raises(ValueError, match="source must hold uint8 or uint16"):
        spinbench.measure(frames.astype(np.float32), fps=500)
    with pytest.raises(ValueError, match=r"looks like one RGB frame"):
        spinbench.measure(frames[0], fps=500)
    with pytest.raises(ValueError, match=r"shape \(N, H, W\) or \(N, H, W, 3\)"):
        spinbench.measure(frames[0, :, :, 0], fps=500)
    with pytest.raises(TypeError):
        spinbench.measure(frames, fps=500, windw=4)


def test_what_cannot_be_done_says_why_and_keeps_the_rows_before_it(rendered, tmp_path):
    with pytest.raises(spinbench.SpinbenchError, match="No such file"):
        spinbench.measure(tmp_path / "nothing-here", fps=500)
    broken = tmp_path / "broken"
    broken.mkdir()
    for p in sorted(rendered.glob("frame_*.png")):
        (broken / p.name).write_bytes(p.read_bytes())
    last = sorted(broken.glob("frame_*.png"))[-1]
    last.write_bytes(b"\x89PNG\r\n\x1a\n not a png")
    with pytest.raises(spinbench.SpinbenchError) as e:
        spinbench.measure(broken, fps=500)
    assert last.name in str(e.value)
    rows = e.value.rows
    # Frames 0-10 were read: their windows are kept (7 of 5 frames).
    assert list(rows.columns) == spinbench.MEASURE_COLUMNS
    assert len(rows) == 7 and rows.frame_end.max() == 10


def test_render_measure_verify():
    frames, truth = spinbench.render(SCENE.read_text(), frames=12)
    assert list(truth.frame) == list(range(12))
    df = spinbench.measure(frames, fps=500, telecentric=True)
    ok = df[df.status == "ok"]
    assert len(ok) == 8
    err = abs(ok.omega_rad_s.to_numpy() / truth.omega_rad_s.iloc[0] - 1)
    assert err.max() < 0.01
    joined = spinbench.verify(SCENE)
    assert joined.attrs["passed"] is True
    (v,) = joined.attrs["verdicts"]
    assert v["passed"] and v["windows"] == v["ok"] == 26
    assert v["median_omega_error"] < 0.01 and v["median_axis_error_deg"] < 1.0
    assert {"omega_err", "axis_err_deg", "truth_omega_rad_s"} <= set(joined.columns)
    with pytest.raises(ValueError, match="scene"):
        spinbench.render("[camera]\nwidth = -3\n")


def test_a_quick_sweep_on_a_two_worker_cluster_is_the_cli_sweep(tmp_path):
    from dask.distributed import Client, LocalCluster

    cli_out = tmp_path / "cli"
    run("sweep", "--quick", "--out", str(cli_out))
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        with Client(cluster) as client:
            s = spinbench.sweep("quick", out=tmp_path / "dask", client=client)
    for name in ("cells.csv", "trials.csv"):
        assert (s.folder / name).read_bytes() == (cli_out / name).read_bytes(), name
    assert len(s.cells) == 18 * 4 and (s.folder / "report.html").exists()
    cells, trials = s
    assert len(trials) == 18 * 6 * 4 and cells is s.cells
    # One machine, the same bytes.
    one = spinbench.sweep("quick", out=tmp_path / "one")
    assert (one.folder / "cells.csv").read_bytes() == (cli_out / "cells.csv").read_bytes()
    # An incomplete set of shards is refused, as `spinbench merge` does.
    run("sweep", "--quick", "--shard", "0/2", "--out", str(tmp_path / "half"))
    with pytest.raises(spinbench.SpinbenchError, match="missing"):
        spinbench._spinbench.sweep_merge([str(tmp_path / "half")], str(tmp_path / "merged"), False)


def test_rust_works_with_the_gil_released(rendered):
    import threading
    import time

    ticks = []
    stop = threading.Event()

    def tick():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    t = threading.Thread(target=tick)
    frames, _ = spinbench.render(SCENE)
    t.start()
    start = time.perf_counter()
    for _ in range(3):
        spinbench.measure(frames, fps=500)
        spinbench.measure(rendered, fps=500)
    end = time.perf_counter()
    stop.set()
    t.join()
    # The other thread kept running while Rust measured: with the GIL
    # held it would stall for whole measurements (about 20 ms each).
    during = [x for x in ticks if start <= x <= end]
    gaps = np.diff(during)
    assert len(during) > 10 and gaps.max() < 0.5 * (end - start) / 6, (len(during), gaps.max())


def test_advise_recommends_what_the_cli_does():
    rig = ["--sphere-diameter-mm", "40", "--px-per-mm", "2.5", "--fps", "1000", "--max-rpm", "1000",
           "--trials", "2", "--marker-color", "red", "--background", "plain", "--blur", "none"]
    text = run("advise", *rig, "--working-distance-mm", "300").stdout
    a = spinbench.advise(40, 2.5, 1000, 1000, trials=2, marker_color="red", background="plain",
                         blur="none", working_distance_mm=300)
    table = [l.split() for l in text.splitlines() if l.startswith(("auto ", "rigid ", "tls ", "paper ", "layout "))]
    assert len(table) == len(a.setups) > 0
    for cells, (_, s) in zip(table, a.setups.iterrows()):
        assert cells[0] == s.method and int(cells[1]) == s.stickers
        assert cells[3] == f"{100 * s.success:.0f}%"
    if a.recommendation is not None:
        r = a.recommendation
        assert f"recommendation: {r['stickers']} stickers of {r['diameter_mm']:.2f} mm" in text
        c = a.confirmed
        assert (c["method"], c["stickers"], c["diameter_mm"]) == (r["method"], r["stickers"], r["diameter_mm"])
        assert f"on fresh trials (2x as many, another seed): {100 * c['success']:.0f} % success" in text
    assert abs(a.lens["distance_radii"] - 15.0) < 1e-12 and abs(a.lens["focal_px"] - 750.0) < 1e-9
    with pytest.raises(ValueError, match="px_per_mm must be > 0"):
        spinbench.advise(40, -1, 1000, 1000)
    with pytest.raises(ValueError, match="background must be plain, wall or any"):
        spinbench.advise(40, 2.5, 1000, 1000, background="sky")


def test_the_docstring_examples_run():
    failures, tried = doctest.testmod(spinbench, optionflags=doctest.ELLIPSIS)
    assert tried >= 8 and failures == 0


def test_frames_out_of_time_order_are_named_in_the_notes(tmp_path):
    """Frames numbered in the text order of their names (0, 1, 10..19, 2,
    20..29, 3..9): the notes name the jumps, as the CLI prints them."""
    rendered = tmp_path / "rendered"
    run("render", str(SCENE), "--out", str(rendered), "--frames", "30")
    pngs = sorted(rendered.glob("*.png"))
    assert len(pngs) == 30, pngs
    scrambled = tmp_path / "scrambled"
    scrambled.mkdir()
    for k, name in enumerate(sorted(str(i) for i in range(30))):
        (scrambled / f"img{k:04}.png").write_bytes(pngs[int(name)].read_bytes())
    df = spinbench.measure(scrambled, fps=500)
    jumps = [n for n in df.attrs["notes"] if "jump" in n]
    assert len(jumps) == 1 and "frame 12" in jumps[0] and "22|23" in jumps[0], df.attrs["notes"]
    ordered = spinbench.measure(rendered, fps=500)
    assert not [n for n in ordered.attrs["notes"] if "jump" in n]
