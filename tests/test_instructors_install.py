"""The instructors' install keeps the kit's pins: requirements-instructors.txt resolves, with
nbgrader and copydetect, to exactly the versions environment.txt pins (pip's own resolver,
``--dry-run --ignore-installed``, so that what this environment holds plays no part)."""

import json
import re
import subprocess
import sys
from pathlib import Path

from packaging.markers import Marker
from packaging.utils import canonicalize_name

ROOT = Path(__file__).resolve().parents[1]


def pins(path):
    """``{name: version}`` of the ``name==version`` lines of a requirements file that apply here."""
    found = {}
    for line in Path(path).read_text().splitlines():
        match = re.match(r"\s*([A-Za-z0-9_.\-]+)==([^\s;#]+)\s*(?:;\s*([^#]+))?", line)
        if match and (match[3] is None or Marker(match[3]).evaluate()):
            found[canonicalize_name(match[1])] = match[2]
    return found


def test_the_instructors_install_keeps_every_pin_of_the_kit():
    done = subprocess.run([sys.executable, "-m", "pip", "install", "--dry-run", "--quiet",
                           "--ignore-installed", "--report", "-", "-r",
                           "requirements-instructors.txt"], cwd=ROOT, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    report = json.loads(done.stdout)
    resolved = {canonicalize_name(item["metadata"]["name"]): item["metadata"]["version"]
                for item in report["install"]}
    wanted = pins(ROOT / "environment.txt") | pins(ROOT / "requirements-instructors.txt")
    assert {"nbgrader", "copydetect", "jupyterlab"} <= set(wanted)
    moved = {name: (version, resolved.get(name)) for name, version in wanted.items()
             if resolved.get(name) != version}
    assert moved == {}, f"pinned -> resolved: {moved}"
