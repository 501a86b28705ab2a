"""Headless Chromium and poppler helpers for the report tests (skip cleanly when absent)."""

from __future__ import annotations

import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run",
                  "--enable-logging=stderr", "--v=0")


def chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.skip("Debian 'chromium' is not installed (apt-get install chromium); .ci/run "
                    "installs it")
    return exe


def poppler(tool: str) -> str:
    exe = shutil.which(tool)
    if exe is None:
        pytest.skip(f"poppler-utils '{tool}' is not installed (apt-get install poppler-utils)")
    return exe


def render(html: Path, *extra: str, timeout: float = 90) -> tuple[str, list[str]]:
    """Load ``html`` in a fresh headless Chromium profile; return (DOM, console lines)."""
    with tempfile.TemporaryDirectory(prefix="snap-chromium-") as prof:
        proc = subprocess.run(
            [chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={prof}", *extra,
             "--dump-dom", html.resolve().as_uri()],
            capture_output=True, text=True, timeout=timeout, check=False)
    console = [ln for ln in proc.stderr.splitlines() if ":CONSOLE" in ln]
    assert proc.returncode == 0, proc.stderr[-2000:]
    return proc.stdout, console


def screenshot(html: Path, png: Path, size: str = "1200,3000", timeout: float = 90) -> Path:
    """A full-width screenshot of ``html``."""
    with tempfile.TemporaryDirectory(prefix="snap-chromium-") as prof:
        subprocess.run([chromium(), *CHROMIUM_FLAGS, f"--user-data-dir={prof}",
                        f"--window-size={size}", f"--screenshot={png}", html.resolve().as_uri()],
                       capture_output=True, timeout=timeout, check=True)
    return png


def pdf_pages(pdf: Path) -> int:
    out = subprocess.run([poppler("pdfinfo"), str(pdf)], capture_output=True, text=True,
                         check=True).stdout
    return int(next(ln.split()[-1] for ln in out.splitlines() if ln.startswith("Pages:")))


def pdf_page_ink(pdf: Path, workdir: Path, dpi: int = 30) -> list[float]:
    """Share of non-white pixels on each page, rendered with pdftoppm (grey PGM)."""
    import numpy as np

    prefix = workdir / "page"
    subprocess.run([poppler("pdftoppm"), "-r", str(dpi), "-gray", str(pdf), str(prefix)],
                   check=True, capture_output=True)
    shares = []
    for f in sorted(workdir.glob("page-*.pgm"), key=lambda p: int(p.stem.split("-")[-1])):
        data = f.read_bytes()
        # binary PGM: 'P5\n<w> <h>\n<max>\n' then w*h bytes
        parts = data.split(b"\n", 3)
        w, h = (int(v) for v in parts[1].split())
        pix = np.frombuffer(parts[3][: w * h], dtype=np.uint8)
        shares.append(float(np.mean(pix < 200)))
    return shares
