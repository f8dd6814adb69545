"""scripts/report.py RUN_DIR (artrack-report): one self-contained HTML page from a real run of
the built artrack on the bundled sample (60 frames, --smooth), its sections and numbers, a batch
folder, bad input; and the page as headless Chromium draws it, its plots checked in the
screenshot's pixels against a page with the plots taken out."""

import html as html_lib
import json
import os
import re
import runpy
import shutil
import subprocess
import sys

import numpy as np
import pytest

from artrack import _commands
from conftest import SOURCE_DIR, run_cli

REPORT = os.path.join(SOURCE_DIR, "scripts", "report.py")
SECTIONS = ("summary", "timing", "errors", "states", "trajectory", "jitter")


def report(*args):
    return subprocess.run([sys.executable, REPORT, *map(str, args)], capture_output=True,
                          text=True, timeout=300)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "run"
    r = run_cli(["overlay", "--no-progress", "--frames", "0:60", "--smooth", "--out-dir", str(out)])
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def page(run_dir):
    r = report(run_dir, "--smooth")
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == f"report: {run_dir / 'report.html'}"
    return run_dir / "report.html"


@pytest.fixture(scope="module")
def module():
    return runpy.run_path(REPORT, run_name="report")


def test_the_page_is_self_contained_and_has_each_section(page):
    text = page.read_text()
    assert text.startswith("<!DOCTYPE html>")
    # Nothing fetched: no script, no style sheet or image by address, no http(s) link at all.
    assert not re.search(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//""", text, re.I)
    assert not re.search(r"<(?:script|link|img|iframe|object|embed)\b", text, re.I)
    assert not re.search(r"url\(\s*['\"]?(?:https?:)?//", text, re.I)
    for section in SECTIONS:
        assert f'<section id="{section}">' in text, section
    plots = re.findall(r'<svg class="plot" id="plot-([\w-]+)"', text)
    assert plots == ["stage-bars", "stage-series", "errors", "states", "trajectory-0", "jitter"]
    # The smoothed trajectory is drawn (legend), the summary holds the run's figures.
    assert "smoothed" in text and "smooth_*" in text
    assert "<th>frames</th><td>60 (0 undecodable)</td>" in text
    assert "<th>tracked</th>" in text and "<td>board</td>" in text
    # No two elements share an id (the plots' clip paths, markers and glyphs), and every
    # reference is to an id on the page.
    ids = re.findall(r'\bid="([^"]+)"', text)
    assert len(ids) == len(set(ids))
    for ref in re.findall(r'(?:href="#|url\(#)([^"\)]+)', text):
        assert ref in ids, ref


def test_jitter_is_timing_jsons_and_steps_are_the_poses(run_dir, module):
    targets, has_smooth = module["load_poses"](str(run_dir / "poses.csv"))
    timing = json.loads((run_dir / "timing.json").read_text())["targets"]["board"]
    assert has_smooth and list(targets) == ["board"]
    board = targets["board"]
    assert set(board["state"]) == {"acquired", "tracked"}
    frames = set(board["frame"])
    for poses, j in ((board["pose"], timing), (board["smooth"], timing["smoothed"])):
        sd = module["second_differences"](poses, frames)
        assert len(sd) == 58
        rms_t = np.sqrt(np.mean([d[1] ** 2 for d in sd]))
        rms_r = np.sqrt(np.mean([d[2] ** 2 for d in sd]))
        # Every frame is tracked here, so the page's jitter is timing.json's (poses.csv's digits).
        assert rms_t == pytest.approx(j["jitter_translation"], rel=1e-3)
        assert rms_r == pytest.approx(j["jitter_rotation_deg"], rel=1e-3)
    st = module["steps"](board["pose"], frames)
    assert len(st) == 59
    # The camera's step is the distance between its positions in the target's frame.
    R, t = board["pose"][1]
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-9)
    c0, c1 = (module["camera_position"](board["pose"][f]) for f in (0, 1))
    assert st[0][1] == pytest.approx(np.linalg.norm(c1 - c0))


def test_artrack_report_writes_the_page_where_told(run_dir, tmp_path):
    out = tmp_path / "elsewhere.html"
    assert _commands.report([str(run_dir), "-o", str(out)]) in (0, None)
    text = out.read_text()
    for section in SECTIONS:
        assert f'<section id="{section}">' in text
    # Without --smooth the smoothed poses are not drawn; the summary says they are there.
    assert "add --smooth to show them" in text
    assert sorted(os.listdir(tmp_path)) == ["elsewhere.html"]  # no temporary left


def test_a_batch_folder_gets_its_table_and_a_part_per_entry(run_dir, tmp_path):
    batch = tmp_path / "batch"
    shutil.copytree(run_dir, batch / "clip1", ignore=shutil.ignore_patterns("report.html"))
    (batch / "batch_summary.json").write_text(json.dumps({"entries": [
        {"id": "clip1", "status": "ok", "frames": 60, "fps": 50.0, "frames_without_pose": 0,
         "targets_seen": ["board"]},
        {"id": "broken", "status": "bad_input", "frames": None, "fps": None,
         "error": "overlay: missing.mp4: cannot open"}], "ok": 1, "failed": 1}))
    r = report(batch)
    assert r.returncode == 0, r.stderr
    text = (batch / "report.html").read_text()
    assert '<a href="#e0-summary">clip1</a>' in text and "bad_input" in text
    assert "overlay: missing.mp4: cannot open" in text
    for section in SECTIONS:
        assert f'<section id="e0-{section}">' in text
    assert 'id="plot-e0-stage-series"' in text


def write(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize("case, expected", [
    ("no_folder", r"nowhere: no such folder"),
    ("no_poses", r"poses\.csv: missing"),
    ("no_timing", r"timing\.json: missing"),
    ("bad_number", r"poses\.csv: line 4: tx: 'abc' is not a number"),
    ("no_column", r"poses\.csv: column reprojection_rms_px: missing"),
    ("bad_state", r"poses\.csv: line 2: track: 'lots' is not one of"),
    ("empty_poses", r"poses\.csv: empty"),
    ("timing_not_json", r"timing\.json: cannot read timing report"),
    ("timing_field", r"timing\.json: frames\[1\]\.detect_ms: missing"),
    ("smooth_without_columns", r"poses\.csv: column smooth_tx: missing"),
])
def test_bad_input_is_one_line_exit_2_and_no_page(run_dir, tmp_path, case, expected):
    d = tmp_path / "run"
    shutil.copytree(run_dir, d, ignore=shutil.ignore_patterns("report.html"))
    poses = (d / "poses.csv").read_text().splitlines(keepends=True)
    args = [d]
    if case == "no_folder":
        args = [tmp_path / "nowhere"]
    elif case == "no_poses":
        (d / "poses.csv").unlink()
    elif case == "no_timing":
        (d / "timing.json").unlink()
    elif case == "bad_number":
        cells = poses[3].split(",")
        cells[8] = "abc"
        poses[3] = ",".join(cells)
        write(d / "poses.csv", "".join(poses))
    elif case == "no_column":
        poses[0] = poses[0].replace("reprojection_rms_px", "rms")
        write(d / "poses.csv", "".join(poses))
    elif case == "bad_state":
        poses[1] = poses[1].replace(",acquired,", ",lots,")
        write(d / "poses.csv", "".join(poses))
    elif case == "empty_poses":
        write(d / "poses.csv", "")
    elif case == "timing_not_json":
        write(d / "timing.json", '{"frames": [')
    elif case == "timing_field":
        timing = json.loads((d / "timing.json").read_text())
        del timing["frames"][1]["detect_ms"]
        write(d / "timing.json", json.dumps(timing))
    elif case == "smooth_without_columns":
        header = poses[0].split(",")
        keep = header.index("smooth")
        write(d / "poses.csv", "".join(",".join(l.rstrip("\n").split(",")[:keep]) + "\n"
                                       for l in poses))
        args.append("--smooth")
    before = sorted(os.listdir(d)) if d.exists() else []
    r = report(*args)
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert re.search(expected, r.stderr), r.stderr
    assert "Traceback" not in r.stderr
    if d.exists():
        assert sorted(os.listdir(d)) == before  # no page, no temporary


# ---- Headless Chromium ---------------------------------------------------------------------

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="Debian's chromium is not installed (scripts/setup.sh installs it)")
WIDTH = 1200
# Added to a copy of the page only: each figure's box and the page's height, read back from
# the DOM Chromium dumps (the report itself has no script).
BOXES = """<script>document.body.setAttribute("data-boxes", JSON.stringify({
  height: document.documentElement.scrollHeight,
  figures: [...document.querySelectorAll("figure.chart")].map(f => {
    const r = f.getBoundingClientRect();
    return [f.id, r.left + scrollX, r.top + scrollY, r.width, r.height]; })}));</script>"""


def chromium(args, tmp_path, timeout=180):
    r = subprocess.run([CHROMIUM, "--headless", "--disable-gpu", "--no-sandbox",
                        "--hide-scrollbars", "--no-first-run", "--disable-extensions",
                        f"--user-data-dir={tmp_path / 'chromium-profile'}", *args],
                       capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def layout(page_path, tmp_path):
    probe = tmp_path / (page_path.stem + ".probe.html")
    probe.write_text(page_path.read_text().replace("</body>", BOXES + "</body>"))
    dom = chromium(["--dump-dom", f"--window-size={WIDTH},4000", probe.as_uri()], tmp_path)
    m = re.search(r'data-boxes="([^"]*)"', dom)
    assert m, dom[:500]
    return json.loads(html_lib.unescape(m.group(1)))


def screenshot(page_path, tmp_path):
    """The page drawn by headless Chromium at WIDTH, the whole page in one image, and its
    figures' boxes."""
    boxes = layout(page_path, tmp_path)
    height = max(4000, int(boxes["height"]) + 20)
    png = tmp_path / (page_path.stem + ".png")
    chromium([f"--screenshot={png}", f"--window-size={WIDTH},{height}", page_path.as_uri()],
             tmp_path)
    import matplotlib.image
    image = matplotlib.image.imread(str(png))[:, :, :3]
    assert image.shape[:2] == (height, WIDTH), image.shape
    return image, boxes, png


def plots_drawn(image, boxes):
    """What is wrong with the figures as drawn: each must be a sizeable box, mostly not blank,
    with coloured pixels (data: lines, bars, bands; axes and text are black or grey); and the
    page must hold the charts' colours. An empty list: the plots are drawn."""
    problems = []
    figures = boxes["figures"]
    if len(figures) < 6:
        problems.append(f"{len(figures)} figures")
    for name, x, y, w, h in figures:
        if w < 600 or h < 150:
            problems.append(f"{name}: {w:.0f}x{h:.0f} px")
            continue
        region = image[int(y):int(y + h), int(x):int(x + w)]
        ink = (region.min(axis=2) < 0.9).mean()
        coloured = int(((region.max(axis=2) - region.min(axis=2)) > 0.25).sum())
        if ink < 0.03 or coloured < 400:
            problems.append(f"{name}: {ink:.1%} drawn, {coloured} coloured pixels")
    # Colours the charts draw with: the stages' bars, the tracked state's band, the measured
    # and the smoothed trajectory.
    for hex_ in ("#4c72b0", "#dd8452", "#55a868", "#c44e52", "#1f77b4", "#d62728"):
        rgb = np.array([int(hex_[i:i + 2], 16) / 255 for i in (1, 3, 5)])
        n = int((np.abs(image - rgb).max(axis=2) < 0.05).sum())
        if n < 30:
            problems.append(f"colour {hex_}: {n} pixels")
    return problems


@needs_chromium
def test_chromium_draws_the_plots(page, tmp_path):
    shown = tmp_path / "report.html"
    shutil.copy(page, shown)
    image, boxes, png = screenshot(shown, tmp_path)
    assert [f[0] for f in boxes["figures"]] == [
        "fig-stage-bars", "fig-stage-series", "fig-errors", "fig-states", "fig-trajectory-0",
        "fig-jitter"]
    assert plots_drawn(image, boxes) == [], png
    # The same check on the page with its plots taken out fails: it can fail.
    blank = tmp_path / "no_plots.html"
    blank.write_text(re.sub(r"<svg class=\"plot\".*?</svg>", "", shown.read_text(), flags=re.S))
    assert "<svg" not in blank.read_text()
    image, boxes, png = screenshot(blank, tmp_path)
    problems = plots_drawn(image, boxes)
    # Every figure is found wanting, and the lines' colours are missing (the state colours'
    # swatches in a caption remain).
    assert [p.split(":")[0] for p in problems if p.startswith("fig-")] == [
        f[0] for f in boxes["figures"]], problems
    assert {"colour #1f77b4", "colour #d62728"} <= {p.split(":")[0] for p in problems}, problems
    # And a page whose charts are axes without data (as the batch chart's empty panel was)
    # fails too: every element drawn in a colour that is not a grey hidden by a style sheet.
    empty = tmp_path / "empty_axes.html"
    text = shown.read_text()
    colours = {c for c in re.findall(r"#[0-9a-f]{6}\b", text) if len({c[1:3], c[3:5], c[5:7]}) > 1}
    hide = ", ".join(f'svg.plot [style*="{c}"]' for c in sorted(colours))
    empty.write_text(text.replace("</head>", f"<style>{hide} {{ visibility: hidden }}</style></head>"))
    image, boxes, png = screenshot(empty, tmp_path)
    problems = plots_drawn(image, boxes)
    assert [p.split(":")[0] for p in problems if p.startswith("fig-")] == [
        f[0] for f in boxes["figures"]], problems
