"""Where the tests find their files: the repository, its ``tests/data`` and the shared real
laser logs (``../shared/data/laser`` beside the repository, present on the development
machines and in CI when ``shared/`` is checked out next to the clone)."""

from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
DATA = REPO / "tests" / "data"
LASER = REPO.parent / "shared" / "data" / "laser"
