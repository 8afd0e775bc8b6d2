"""Write plain data (dicts, lists, str, int, float, bool) as TOML, with inline tables and arrays.

The standard library reads TOML (``tomllib``) but does not write it; sweeps write each case's model file
with this, and the fuzz tests their generated documents. NaN and ±inf are written as TOML's nan/inf.
"""

from __future__ import annotations

import math
from typing import Any

__all__ = ["dumps", "toml_value", "toml_string"]


def dumps(data: dict[str, Any]) -> str:
    """A TOML document: one ``key = value`` line per top-level key."""
    return "".join(f"{toml_key(k)} = {toml_value(v)}\n" for k, v in data.items())


def toml_key(key: str) -> str:
    """A quoted key (always valid)."""
    return toml_string(str(key))


#: Characters a TOML basic string must escape: the quote, the backslash and the control characters but tab.
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def toml_string(text: str) -> str:
    """A TOML basic string. Every character but the quote, the backslash and the control characters (which
    are escaped) is written as itself, so that characters beyond U+FFFF stay single characters (JSON's
    surrogate-pair escapes are not valid TOML); TypeError for a lone surrogate, which no TOML file holds."""
    out = []
    for ch in text:
        code = ord(ch)
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif (code < 0x20 and ch != "\t") or code == 0x7F:
            out.append(f"\\u{code:04x}")
        elif 0xD800 <= code <= 0xDFFF:
            raise TypeError(f"cannot write the lone surrogate U+{code:04X} of {text!r} as TOML")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def toml_value(v: Any) -> str:
    """The TOML literal of a value; TypeError for anything TOML cannot hold."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return toml_string(v)
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{toml_key(k)} = {toml_value(x)}" for k, x in v.items()) + " }"
    if isinstance(v, list | tuple):
        return "[" + ", ".join(toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} {v!r} as TOML")
