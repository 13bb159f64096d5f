"""MJCF models and presets shipped with wheelchair-twin (see models/README.md).

``models.path("wheelchair.xml")`` gives the absolute path of a shipped file, so the
package works from a wheel as well as from a checkout.
"""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parent


def path(*parts: str) -> Path:
    """Absolute path of a file shipped in ``models/``."""
    return ROOT.joinpath(*parts)
