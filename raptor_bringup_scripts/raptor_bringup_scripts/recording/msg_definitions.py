"""Message definitions and type hashes in the form rosbag2 stores them in MCAP.

- `full_definition(type_name)`: the `ros2msg` schema text rosbag2 writes: the
  type's own .msg text, then for every dependency (depth first, each once, in
  sorted order per message) a line of 80 '=', a line `MSG: pkg/Type` and the
  dependency's .msg text. The .msg files come from `share/<pkg>/msg/` of every
  prefix in AMENT_PREFIX_PATH and of this interpreter's prefix (the ROS wheels
  install their share/ folders there).
- `type_hash(type_name)`: the RIHS01 type-description hash, read from the
  `share/<pkg>/msg/<Type>.json` file rosidl generates next to the .msg.
  (tf2_msgs, which has no wheel, is built into the venv by setup.sh with its .json.)
"""

from __future__ import annotations

import copy
from functools import lru_cache
import hashlib
import json
import os
from pathlib import Path
import re
import sys

SEPARATOR = '=' * 80
TF_MESSAGE = 'tf2_msgs/msg/TFMessage'

_PRIMITIVES = frozenset(
    {
        'bool',
        'byte',
        'char',
        'float32',
        'float64',
        'int8',
        'uint8',
        'int16',
        'uint16',
        'int32',
        'uint32',
        'int64',
        'uint64',
        'string',
        'wstring',
    }
)
# A field's type at the start of a line: "pkg/Type[] name" or "Type name".
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')


class DefinitionNotFound(LookupError):
    """No .msg file for a type in any known share folder."""


def split_type(type_name: str) -> tuple[str, str, str]:
    """('pkg', 'msg', 'Type') from 'pkg/msg/Type' or 'pkg/Type'."""
    parts = type_name.split('/')
    if len(parts) == 2:
        return parts[0], 'msg', parts[1]
    if len(parts) == 3:
        return parts[0], parts[1], parts[2]
    raise ValueError(f'not a ROS type name: {type_name!r}')


def share_prefixes() -> list[Path]:
    """Install prefixes searched for share/<pkg>/ (AMENT_PREFIX_PATH, then sys.prefix)."""
    found = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    found.append(Path(sys.prefix))
    return found


def _interface_file(type_name: str, suffix: str) -> Path:
    pkg, ns, name = split_type(type_name)
    for prefix in share_prefixes():
        path = prefix / 'share' / pkg / ns / f'{name}{suffix}'
        if path.is_file():
            return path
    raise DefinitionNotFound(
        f'{pkg}/{ns}/{name}{suffix} not found under share/ of {share_prefixes()}'
    )


def msg_text(type_name: str) -> str:
    """Return the .msg text of one type."""
    return _interface_file(type_name, '.msg').read_text()


def dependencies(text: str, package: str) -> list[str]:
    """Sorted 'pkg/Type' names of the non-primitive field types in a .msg text."""
    deps = set()
    for match in _FIELD_TYPE.finditer(text):
        name = match.group(1)
        if name in _PRIMITIVES:
            continue
        deps.add(name if '/' in name else f'{package}/{name}')
    return sorted(deps)


@lru_cache(maxsize=None)
def full_definition(type_name: str) -> str:
    """Return the complete `ros2msg` definition text of `type_name` (rosbag2's layout)."""
    seen: set[str] = set()

    def expand(name: str, depth: int) -> str:
        if depth > 50:
            raise ValueError(f'{type_name}: definition nesting too deep')
        text = msg_text(name)
        out = text
        for dep in dependencies(text, split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                out += f'\n{SEPARATOR}\nMSG: {dep}\n' + expand(dep, depth + 1)
        return out

    return expand(type_name, 0)


def rihs01(description: dict) -> str:
    """RIHS01 hash of a type description ({type_description, referenced_type_descriptions})."""
    hashable = copy.deepcopy(description)
    for td in [hashable['type_description'], *hashable['referenced_type_descriptions']]:
        for field in td['fields']:
            field.pop('default_value', None)
    text = json.dumps(hashable, ensure_ascii=True, separators=(', ', ': '), sort_keys=False)
    return 'RIHS01_' + hashlib.sha256(text.encode('utf-8')).hexdigest()


def type_description(type_name: str) -> dict:
    """Return the installed type description (type_description_msg of the rosidl .json)."""
    return json.loads(_interface_file(type_name, '.json').read_text())['type_description_msg']


@lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """RIHS01 hash string of a type ('' when its description is not installed)."""
    try:
        return rihs01(type_description(type_name))
    except DefinitionNotFound:
        return ''


def message_class(type_name: str) -> type:
    """Return the Python message class of 'pkg/msg/Type' (ImportError/AttributeError if absent)."""
    import importlib

    pkg, ns, name = split_type(type_name)
    return getattr(importlib.import_module(f'{pkg}.{ns}'), name)
