"""Reading a configuration file as YAML 1.2, within stated limits, or saying in one line why not.

PyYAML reads YAML 1.1, whose implicit scalars lie to a user who means 1.2: ``1:30`` is 90
(sexagesimal), ``010`` is 8, ``0b101`` is 5, ``yes`` is true, and ``1e4`` is a string. Here every
plain scalar follows the YAML 1.2 core schema: integers ``123``, ``0o17``, ``0x1F``; floats
``1.5``, ``1e4``, ``.inf``, ``.nan``; ``true``/``false``; ``null``/``~``; anything else is a
string, which the schema then refuses for a number with a message naming the key.

Limits (a config file is small; nothing a user writes may hang, exhaust memory or crash):

- a regular file of at most MAX_BYTES (a FIFO, a device such as /dev/zero, a folder: refused);
- UTF-8 text;
- at most MAX_NODES nodes once aliases are expanded (an alias bomb is refused, not expanded),
  nested at most MAX_DEPTH deep;
- every mapping key a plain name (not a list, a mapping, a number, a bool or null), once.
"""
from __future__ import annotations

import os
import pathlib
import re
import stat
from typing import Any

import yaml

MAX_BYTES = 1 << 20
MAX_NODES = 10_000
MAX_DEPTH = 32


class YamlProblem(ValueError):
    """Why a file is not a configuration this reader takes, in one line."""


_INT = re.compile(r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$")
_FLOAT = re.compile(r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$")
_BOOL = re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$")
_NULL = re.compile(r"^(?:~|null|Null|NULL|)$")


class _Loader(yaml.SafeLoader):
    """SafeLoader with the YAML 1.2 core schema's implicit scalars."""

    yaml_implicit_resolvers: dict = {}

    def construct_yaml_int(self, node):
        text = self.construct_scalar(node)
        try:
            if text.startswith("0o"):
                return int(text[2:], 8)
            return int(text, 16) if text.startswith("0x") else int(text, 10)
        except ValueError:  # past Python's 4300-digit limit: beyond every range the schema allows
            return float("-inf") if text.startswith("-") else float("inf")

    def construct_yaml_float(self, node):
        text = self.construct_scalar(node).lower()
        if text.endswith(".inf"):
            return float("-inf") if text.startswith("-") else float("inf")
        return float("nan") if text == ".nan" else float(text)


for tag, rx, first in (("bool", _BOOL, "tTfF"), ("int", _INT, "-+0123456789"),
                       ("float", _FLOAT, "-+0123456789."), ("null", _NULL, ["~", "n", "N", ""])):
    _Loader.add_implicit_resolver(f"tag:yaml.org,2002:{tag}", rx, list(first))
_Loader.add_constructor("tag:yaml.org,2002:int", _Loader.construct_yaml_int)
_Loader.add_constructor("tag:yaml.org,2002:float", _Loader.construct_yaml_float)


def _short(text: str, n: int = 60) -> str:
    return text if len(text) <= n else text[: n - 3] + "..."


def _where(node: yaml.Node) -> str:
    return f"line {node.start_mark.line + 1}"


def _check_graph(root: yaml.Node) -> None:
    """Count nodes with aliases expanded (stop at MAX_NODES), bound the depth, check the keys."""
    count = 0
    stack: list[tuple[yaml.Node, int]] = [(root, 1)]
    while stack:
        node, depth = stack.pop()
        count += 1
        if count > MAX_NODES:
            raise YamlProblem(f"more than {MAX_NODES} values once aliases are expanded: not a configuration file")
        if depth > MAX_DEPTH:
            raise YamlProblem(f"{_where(node)}: nested deeper than {MAX_DEPTH} levels: not a configuration file")
        if isinstance(node, yaml.MappingNode):
            seen: set[str] = set()
            for key, value in node.value:
                if not (isinstance(key, yaml.ScalarNode) and key.tag == "tag:yaml.org,2002:str" and key.value):
                    shown = (_short(repr(key.value)) if isinstance(key, yaml.ScalarNode)
                             else f"a {type(key).__name__[:-4].lower()}")
                    raise YamlProblem(f"{_where(key)}: key {shown} is not a name: keys are names such as k_fy_npm")
                if key.value in seen:
                    raise YamlProblem(f"{_where(key)}: duplicate key {key.value!r}")
                seen.add(key.value)
                stack.append((value, depth + 1))
        elif isinstance(node, yaml.SequenceNode):
            stack.extend((item, depth + 1) for item in node.value)


def _check_nesting(text: str) -> None:
    """Bound the nesting on the event stream, before the (recursive) composer sees it."""
    depth = 0
    try:
        for event in yaml.parse(text, Loader=_Loader):
            if isinstance(event, (yaml.MappingStartEvent, yaml.SequenceStartEvent)):
                depth += 1
                if depth > MAX_DEPTH:
                    raise YamlProblem(f"line {event.start_mark.line + 1}: nested deeper than {MAX_DEPTH} levels: "
                                      "not a configuration file")
            elif isinstance(event, (yaml.MappingEndEvent, yaml.SequenceEndEvent)):
                depth -= 1
    except yaml.YAMLError as err:
        raise YamlProblem(_short(f"not valid YAML: {err}".replace("\n", " "), 300)) from None


def read(path: str | pathlib.Path) -> Any:
    """The file's data, or YamlProblem saying in one line why not (OSError for an unreadable path)."""
    path = pathlib.Path(path)
    st = os.stat(path)
    if not stat.S_ISREG(st.st_mode):
        raise YamlProblem("not a regular file (a folder, a FIFO or a device): give a YAML file")
    if st.st_size > MAX_BYTES:
        raise YamlProblem(f"{st.st_size} bytes: a configuration file is at most {MAX_BYTES} bytes")
    with open(path, "rb") as f:
        raw = f.read(MAX_BYTES + 1)
    if len(raw) > MAX_BYTES:
        raise YamlProblem(f"more than {MAX_BYTES} bytes: a configuration file is at most that")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise YamlProblem(f"not UTF-8 text (byte 0x{raw[err.start]:02x} at offset {err.start})") from None
    _check_nesting(text)
    loader = _Loader(text)
    try:
        root = loader.get_single_node()
        if root is None:
            return None
        _check_graph(root)
        return loader.construct_document(root)
    except yaml.YAMLError as err:
        raise YamlProblem(_short(f"not valid YAML: {err}".replace("\n", " "), 300)) from None
    finally:
        loader.dispose()
