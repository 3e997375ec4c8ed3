"""The one-command set-up names what the machine lacks, before it changes anything."""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

SETUP = Path(__file__).resolve().parents[4] / "scripts" / "setup.sh"


def test_setup_without_compiler_or_cmake_names_what_is_missing(tmp_path):
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    base = Path(sys.base_prefix) / "bin" / "python3.11"
    for tool, target in (("python3.11", str(base)), ("bash", shutil.which("bash")), ("dirname", shutil.which("dirname"))):
        (bin_dir / tool).symlink_to(target)
    result = subprocess.run(["bash", str(SETUP)], env={"PATH": str(bin_dir), "HOME": str(tmp_path)},
                            capture_output=True, text=True, timeout=60)
    assert result.returncode != 0
    for needle in ("a C compiler", "CMake", "make"):
        assert f"missing: {needle}" in result.stderr, result.stderr
    assert "install what is missing above" in result.stderr
