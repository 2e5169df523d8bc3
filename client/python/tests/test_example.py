"""examples/decode_plot.py against the real server: it writes a PNG."""

import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("motionprior")  # skips, saying which Debian package is missing
pytest.importorskip("matplotlib", reason="python3-matplotlib is not installed")
import matplotlib.image  # noqa: E402

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "decode_plot.py"


def test_decode_plot_writes_a_png(server, tmp_path):
    output = tmp_path / "plot.png"
    run = subprocess.run([sys.executable, str(EXAMPLE), "--target", server.target, "--duration-s", "2", "-o",
                          str(output)], capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stderr
    assert "121 frames" in run.stdout  # 2 s at 60 fps, both ends included
    assert output.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    height, width, _ = matplotlib.image.imread(output).shape
    assert (width, height) == (1000, 400)  # 10 x 4 inches at 100 dpi
