"""What the exported files must contain, written out by hand: the CSV columns of a SimResult by name, the
summary.json row against Metrics, and decoders for the figures (PNG, PDF, GIF). Shared by the export and CLI
tests. Nothing here calls SimResult.columns(): the layout is spelled out, so a header shuffled against its
data, or two columns swapped, fails.
"""

from __future__ import annotations

import csv
import json
import re
from dataclasses import fields
from pathlib import Path

import numpy as np

from omniadapt import Metrics

ADAPTIVE_STATES = tuple(f"theta_hat_{i}" for i in range(1, 8)) + tuple(f"a_hat_{i}" for i in range(1, 4))
STATE_NAMES = {  # the controllers' STATE_NAMES, in the order of xc
    "SingularityFreeAdaptive": ADAPTIVE_STATES,
    "PureAdaptiveLinearizing": ADAPTIVE_STATES,
    "CertaintyEquivalenceAdaptive": ADAPTIVE_STATES,
    "ComputedTorqueOracle": (),
    "InverseKinematicsPID": (*(f"integral_{i}" for i in range(1, 4)), *(f"rate_filter_{i}" for i in range(1, 4))),
}
DIAGNOSTIC_NAMES = {
    "SingularityFreeAdaptive": ("S", "HS", "w", "rho_bar", "u_a", "u_r"),
    "PureAdaptiveLinearizing": ("S", "HS", "w", "z"),
    "CertaintyEquivalenceAdaptive": ("S", "HS", "w"),
    "ComputedTorqueOracle": ("S", "HS", "w"),
    "InverseKinematicsPID": ("omega_c", "e_w", "u_pid"),
}
AXES = ("x", "y", "theta")


def expected_columns(res, *, states: bool = True) -> dict[str, np.ndarray]:
    """Column name -> the SimResult array it must hold. e_* is computed here from x and x_d."""
    cols: dict[str, np.ndarray] = {"t": res.t}
    for i, a in enumerate(AXES):
        cols[a] = res.x[:, i]
        cols[f"{a}_dot"] = res.x[:, 3 + i]
        cols[f"{a}_d"] = res.xi_d[:, i]
        cols[f"e_{a}"] = res.x[:, i] - res.xi_d[:, i]
    for i in range(3):
        cols[f"u{i + 1}"] = res.u[:, i]
        cols[f"u_cmd{i + 1}"] = res.u_cmd[:, i]
    name = type(res.controller).__name__
    if states:
        names = STATE_NAMES[name]
        assert len(names) == res.xc.shape[1]
        for j, s in enumerate(names):
            cols[s] = res.xc[:, j]
    for d in DIAGNOSTIC_NAMES[name]:
        for i in range(3):
            cols[f"{d}{i + 1}"] = res.diagnostics[d][:, i]
    if res.V is not None:
        cols["V"] = res.V
    return cols


def read_csv(path: Path) -> tuple[list[str], dict[str, np.ndarray]]:
    """The header and each column, looked up by its name in the header."""
    with Path(path).open(newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        rows = list(reader)
    assert all(len(row) == len(header) for row in rows), "a row with more or fewer fields than the header"
    data = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return header, {name: data[:, i] for i, name in enumerate(header)}


def assert_csv_matches(path: Path, res) -> None:
    """Every column of the CSV equals its SimResult array (10 significant digits are written), and the CSV has
    exactly the expected columns."""
    header, cols = read_csv(path)
    expected = expected_columns(res)
    assert len(header) == len(set(header)), "duplicate column names"
    assert set(header) == set(expected), (sorted(set(header) - set(expected)), sorted(set(expected) - set(header)))
    assert header[0] == "t"
    for name, arr in expected.items():
        assert len(cols[name]) == len(res.t), name
        np.testing.assert_allclose(cols[name], arr, rtol=1e-9, atol=1e-300, err_msg=name)


def assert_summary_matches(row: dict, metrics: Metrics) -> None:
    """A summary.json row against Metrics: every Metrics field the row carries equals it (JSON keeps floats
    exactly; NaN is written as null), and the core fields are all there."""
    names = {f.name for f in fields(Metrics)}
    core = {"status", "diverged_at", "final_error", "rms_error", "max_abs_voltage", "settling_time",
            "control_energy", "total_variation"}
    assert core <= set(row), core - set(row)
    for name in names & set(row):
        want = getattr(metrics, name)
        got = row[name]
        if isinstance(want, tuple):
            assert got == [None if v != v else v for v in want], name
        elif isinstance(want, float) and want != want:
            assert got is None, name
        else:
            assert got == want, name


def load_json(path: Path) -> dict:
    text = Path(path).read_text()
    assert "NaN" not in text and "Infinity" not in text  # strict JSON
    return json.loads(text)


def _pixels(image: np.ndarray) -> np.ndarray:
    rgb = image[..., :3]
    if rgb.dtype != np.uint8:
        rgb = np.round(rgb * 255).astype(int)
    return rgb.reshape(-1, 3).astype(int)


def color_count(image: np.ndarray, hex_color: str, tol: int = 8) -> int:
    """Pixels within tol of a colour: lines of the default cycle C0 #1f77b4, C1 #ff7f0e, C2 #2ca02c."""
    c = np.array([int(hex_color[i:i + 2], 16) for i in (0, 2, 4)])
    return int(np.sum(np.all(np.abs(_pixels(image) - c) <= tol, axis=1)))


def check_png(path: Path, size_inches, dpi: float = 120.0, colors: tuple[str, ...] = ("1f77b4",)) -> np.ndarray:
    """A PNG that decodes, is size_inches * dpi pixels, and shows the data lines in the given colours."""
    import matplotlib.image as mpimg

    image = mpimg.imread(path)
    w, h = (round(s * dpi) for s in size_inches)
    assert image.shape[:2] == (h, w), (path, image.shape, (h, w))
    px = _pixels(image)
    assert len(np.unique(px[:, 0] * 65536 + px[:, 1] * 256 + px[:, 2])) > 50, f"{path} is (nearly) blank"
    for c in colors:
        assert color_count(image, c) > 100, f"{path}: no line in #{c}"  # a 1 px line across the axes: > 300
    return image


def check_pdf(path: Path, size_inches, pages: int = 1) -> None:
    """A PDF with the given number of pages, each size_inches * 72 points (matplotlib writes its page
    dictionaries uncompressed)."""
    data = Path(path).read_bytes()
    assert data.startswith(b"%PDF-") and data.rstrip().endswith(b"%%EOF")
    assert len(re.findall(rb"/Type\s*/Page(?![a-zA-Z])", data)) == pages
    boxes = re.findall(rb"/MediaBox\s*\[\s*([\d.\s]+)\]", data)
    assert len(boxes) == pages
    for box in boxes:
        x0, y0, x1, y1 = (float(v) for v in box.split())
        np.testing.assert_allclose([x1 - x0, y1 - y0], np.asarray(size_inches) * 72, atol=0.5)
