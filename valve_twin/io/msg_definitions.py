"""ros2msg definition texts, in the layout rosbag2 writes into MCAP schema records.

A schema is the root type's `.msg` text, then for each type it depends on (depth first,
in order of first use) a block `'\\n' + '=' * 80 + '\\nMSG: pkg/Type\\n' + text`. The texts
come from the `.msg` files the ROS 2 message packages install under `share/<pkg>/msg/`
(AMENT_PREFIX_PATH, then this Python's prefix: where the PyPI wheels put them). The
recorder takes them from `msg_schemas/`, the copies in this repository, which
`python -m valve_twin.io.msg_definitions` regenerates.
"""

from __future__ import annotations

import os
import re
import sys
from pathlib import Path

SEPARATOR = '=' * 80
PRIMITIVES = {'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16',
              'uint16', 'int32', 'uint32', 'int64', 'uint64', 'string', 'wstring'}
_IDL = {'float64': 'double', 'float32': 'float', 'bool': 'boolean', 'byte': 'octet',
        'char': 'uint8'}
_ARRAY = re.compile(r'^(?P<base>[^\[]+)(\[(?P<bound><=)?(?P<size>\d*)\])?$')
_CONSTANT = re.compile(r'^\w+\s*=')
_REPO_SCHEMAS = Path(__file__).resolve().parents[2] / 'msg_schemas'


class SchemaError(LookupError):
    """A message type whose definition cannot be found or read."""


def _prefixes() -> list[Path]:
    paths = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    return paths + [Path(sys.prefix)]


def msg_file(type_name: str) -> Path:
    """'std_msgs/msg/Float64' -> the installed share/std_msgs/msg/Float64.msg."""
    package, kind, name = _split(type_name)
    for prefix in _prefixes():
        path = prefix / 'share' / package / kind / f'{name}.msg'
        if path.is_file():
            return path
    raise SchemaError(f'no definition of {type_name}: {package}/{kind}/{name}.msg is not under '
                      f'share/ of {", ".join(map(str, _prefixes()))}')


def _split(type_name: str) -> tuple[str, str, str]:
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise SchemaError(f'not a message type name: {type_name!r} (use pkg/msg/Type)')
    return parts[0], parts[1], parts[2]


def fields(text: str, package: str) -> dict[str, str]:
    """The fields of one .msg block as {name: IDL type}, as a message class's
    `get_fields_and_field_types()` spells them (constants are not fields)."""
    out = {}
    for line in text.splitlines():
        line = line.split('#', 1)[0].strip()
        if not line:
            continue
        type_token, rest = line.split(None, 1)
        if _CONSTANT.match(rest):
            continue
        out[rest.split()[0]] = _idl_type(type_token, package)     # (a default may follow)
    return out


def _idl_type(token: str, package: str) -> str:
    match = _ARRAY.match(token)
    if match is None:
        raise SchemaError(f'cannot parse the field type {token!r}')
    base, size, bounded = match['base'], match['size'], match['bound']
    if base.startswith('string<='):
        base = f'string<{base[len("string<="):]}>'
    elif base in PRIMITIVES:
        base = _IDL.get(base, base)
    else:
        base = _qualified(base, package)
    if match.group(2) is None:
        return base
    if not size:
        return f'sequence<{base}>'
    return f'sequence<{base}, {size}>' if bounded else f'{base}[{size}]'


def _qualified(base: str, package: str) -> str:
    if '/' in base:
        return base
    return 'std_msgs/Header' if base == 'Header' else f'{package}/{base}'


def _dependencies(text: str, package: str) -> list[str]:
    deps = []
    for idl in fields(text, package).values():
        inner = idl[len('sequence<'):].split(',')[0].rstrip('>') if idl.startswith('sequence<') \
            else idl.split('[')[0]
        if '/' in inner and inner not in deps:
            deps.append(inner)
    return deps


def definition_text(type_name: str) -> str:
    """The full ros2msg schema text of a type (root + dependencies, rosbag2's layout)."""
    package, _, _ = _split(type_name)
    root = msg_file(type_name).read_text()
    blocks: list[tuple[str, str]] = []
    seen: set[str] = set()

    def visit(text: str, pkg: str) -> None:
        for dep in _dependencies(text, pkg):
            if dep in seen:
                continue
            seen.add(dep)
            dep_text = msg_file(dep).read_text()
            blocks.append((dep, dep_text))
            visit(dep_text, dep.split('/')[0])

    visit(root, package)
    return root + ''.join(f'\n{SEPARATOR}\nMSG: {name}\n{text}' for name, text in blocks)


def blocks(schema: str) -> dict[str, str]:
    """Split a schema text into {'pkg/Type': block text}; the root is under ''."""
    parts = schema.split(f'\n{SEPARATOR}\nMSG: ')
    out = {'': parts[0]}
    for part in parts[1:]:
        name, _, text = part.partition('\n')
        out[name] = text
    return out


def schema_path(type_name: str, directory: Path | None = None) -> Path:
    package, kind, name = _split(type_name)
    return (directory or _REPO_SCHEMAS) / package / kind / f'{name}.msg'


def _schema_dirs() -> list[Path]:
    return [_REPO_SCHEMAS] + [p / 'share' / 'valve_twin' / 'msg_schemas' for p in _prefixes()]


def shipped_schema(type_name: str) -> Path | None:
    """The msg_schemas/ file of a type: the repository's, else the installed package's
    (share/valve_twin/msg_schemas under AMENT_PREFIX_PATH or this Python's prefix)."""
    for directory in _schema_dirs():
        path = schema_path(type_name, directory)
        if path.is_file():
            return path
    return None


def schema_text(type_name: str) -> str:
    """The schema the recorder writes: the shipped msg_schemas/ copy, or for a type not
    shipped there, the text built from the installed .msg files."""
    path = shipped_schema(type_name)
    return path.read_text() if path is not None else definition_text(type_name)


def shipped_types(directory: Path | None = None) -> list[str]:
    """The types that have a file under msg_schemas/ ('pkg/msg/Type')."""
    root = directory or _REPO_SCHEMAS
    return sorted(str(p.relative_to(root).with_suffix('')) for p in root.glob('*/*/*.msg'))


def write_schemas(types: list[str], directory: Path | None = None) -> list[Path]:
    """(Re)write the schema files of types; the paths written."""
    written = []
    for type_name in types:
        path = schema_path(type_name, directory)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(definition_text(type_name))
        written.append(path)
    return written


def main(argv: list[str] | None = None) -> int:
    """`python -m valve_twin.io.msg_definitions [TYPE ...]`: regenerate msg_schemas/ (the
    files already there, plus the types named)."""
    types = sorted(set(shipped_types()) | set(sys.argv[1:] if argv is None else argv))
    for path in write_schemas(types):
        print(path.relative_to(_REPO_SCHEMAS.parent))
    return 0


if __name__ == '__main__':
    sys.exit(main())
