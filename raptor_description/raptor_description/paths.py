"""Locate a package's data files (config/, urdf/) in a source tree or an install."""

from __future__ import annotations

import importlib.util
from pathlib import Path


def share_file(package: str, *parts: str) -> Path:
    """Path of `share/<package>/<parts...>`.

    Looks next to the Python package first (source tree or editable install),
    then in the ament index (a colcon install). Raises FileNotFoundError if absent.
    """
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.origin is not None:
        candidate = Path(spec.origin).resolve().parents[1].joinpath(*parts)
        if candidate.exists():
            return candidate
    try:
        from ament_index_python.packages import get_package_share_directory

        candidate = Path(get_package_share_directory(package)).joinpath(*parts)
    except (ImportError, LookupError) as exc:  # PackageNotFoundError is a LookupError
        raise FileNotFoundError(f'{package}: cannot find {"/".join(parts)}') from exc
    if not candidate.exists():
        raise FileNotFoundError(f'{package}: {candidate} does not exist')
    return candidate
