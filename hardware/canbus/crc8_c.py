"""The CRC-8/SAE-J1850 of the cyclic PDOs in C: ``crc8.c``, a CPython extension module.

The pure-Python table loop (``integrity.crc8``, the reference) costs 6.4k instructions for a
13-byte status and a cycle runs 80 of them (each side checks what the other encoded); a
ctypes call alone costs 1-2 us, as much as the loop, so the C is an extension module called
with METH_FASTCALL (about 0.1 us a frame). It is compiled at first use by ``solver.native.library``
(the mechanism of the hybrid model's cycle: cached under ``cache_dir("canbus")``, keyed by
the source, compiler, flags and the Python ABI, verified by its sha256 sidecar, rebuilt when
missing or rejected) and imported from that file.

``native_crc()`` gives the loaded module: ``crc8(start, data, length) -> int`` (as
``integrity.crc8``) and ``seal(buffer, start, offset) -> bytes`` (the CRC of
``buffer[:offset]`` written at ``buffer[offset]``, the whole buffer returned as bytes).
"""

from __future__ import annotations

import functools
import importlib.machinery
import importlib.util
import sys
import sysconfig
from importlib.resources import files
from pathlib import Path
from types import ModuleType

from solver.cache import cache_dir
from solver.native import library

MODULE_NAME = "exo_crc8"  # PyInit_exo_crc8 in crc8.c
SOURCE_FILE = "crc8.c"


def _flags() -> tuple[str, ...]:
    return (*library.CC_FLAGS, f"-I{sysconfig.get_paths()['include']}")


def _abi() -> tuple[str, ...]:
    """What an extension module is compiled against: the interpreter's version and ABI."""
    return (sys.version, str(sysconfig.get_config_var("EXT_SUFFIX")))


def _import(path: Path) -> ModuleType:
    loader = importlib.machinery.ExtensionFileLoader(MODULE_NAME, str(path))
    spec = importlib.util.spec_from_file_location(MODULE_NAME, path, loader=loader)
    if spec is None:
        raise ImportError(f"no module spec for {path}")
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


def build(build_dir: Path) -> Path:
    """The compiled extension in ``build_dir`` (compiled if missing or corrupt)."""
    source = files("hardware.canbus").joinpath(SOURCE_FILE).read_text(encoding="utf-8")
    return library.compile_library(source, build_dir, "libcrc8", _flags(), _abi(), (), SOURCE_FILE)


def load(build_dir: Path) -> ModuleType:
    """Build if needed and import the extension from ``build_dir`` (a library the import
    system rejects is deleted and rebuilt once; CompilationError if that fails too)."""
    _, module = library.load_or_rebuild(lambda: build(build_dir), _import, (ImportError,))
    return module


@functools.cache
def native_crc() -> ModuleType:
    """The process's one loaded CRC extension (from ``cache_dir("canbus")``)."""
    return load(cache_dir("canbus"))
