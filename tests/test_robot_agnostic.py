"""The package names no robot (issue #19, item 5): robot facts live in models/ (the robot
files and models/__init__.py's default) and in the robot adapters, which take every name
from the robot file. A robot name in the package would be a Talos- or G1-only code path."""
import re
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "seiko_drake"
ROBOT_NAMES = re.compile(r"\b(talos|g1|unitree|pal)\b", re.IGNORECASE)


def test_no_robot_is_named_in_the_package():
    hits = []
    for path in sorted(PACKAGE.rglob("*.py")):
        for ln, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
            if ROBOT_NAMES.search(line):
                hits.append(f"{path.relative_to(PACKAGE.parent)}:{ln}: {line.strip()}")
    assert not hits, "robot names outside models/:\n" + "\n".join(hits)


def test_the_pattern_finds_a_robot_name():
    assert ROBOT_NAMES.search("the simulated Talos") and ROBOT_NAMES.search("a G1 foot")
    assert not ROBOT_NAMES.search("palm and g10 and metalosis")
