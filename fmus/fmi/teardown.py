"""A guard against pythonfmu 0.7's use-after-free at process exit (Linux).

Each pythonfmu binary keeps its interpreter state (``PyState``) in a static
``std::shared_ptr`` and also resets that pointer from a ``__attribute__((destructor))``
function, ``finalizePythonInterpreter``. At exit, glibc runs the C++ static destructors first
(its exit handlers): the last reference goes and the state's 128-byte block is freed. The
binary's destructor then runs from ``_dl_fini``, reads the stale pointer and decrements a
reference count inside the freed block — valgrind: "Invalid read of size 4 at
finalizePythonInterpreter ... 8 bytes inside a block of size 128 free'd ... by
__run_exit_handlers", on every normal exit of an fmpy, libcosimpy or ecospy host. Mostly it is
harmless; when the block sits in one of glibc's doubly-linked free lists, the decrement lands
on its ``bk`` pointer and the next allocation aborts the process with "corrupted double-linked
list", after all the work was done.

The guard: in a host that is a Python program, each FMU binary's own
``finalizePythonInterpreter`` is called once, from Python's ``atexit``, while everything is
still alive. It drops the static reference (and frees the state if no instance holds it any
more: in a Python host the state's worker thread finished at start-up); the static destructor
and the binary's destructor then find the pointer empty. The library handle taken here
(``RTLD_NOLOAD``: only a binary the host already loaded) keeps the binary loaded until exit.

Not in a host that is not Python (the ecos command line started with ``LD_PRELOAD``): there the
binary's state owns the interpreter, and it must go last. ``VERENIKI_EXIT_GUARD=0`` turns the
guard off (the tests use it to show the fault it prevents).
"""

from __future__ import annotations

import atexit
import ctypes
import os
import sys
from pathlib import Path

__all__ = ["guard_exit"]

_GUARDED: dict[str, ctypes.CDLL] = {}


def guard_exit(resources: str | None, model_identifier: str) -> bool:
    """Arrange for the binary of the FMU unpacked beside ``resources`` to drop its interpreter
    state at Python's exit. Returns whether it is guarded (False where it does not apply)."""
    if (
        not resources
        or not sys.platform.startswith("linux")
        or not getattr(sys, "orig_argv", None)  # empty: the interpreter is the binary's own
        or os.environ.get("VERENIKI_EXIT_GUARD", "1") == "0"
    ):
        return False
    binary = str(Path(resources).parent / "binaries" / "linux64" / f"{model_identifier}.so")
    if binary in _GUARDED:
        return True
    try:
        library = ctypes.CDLL(binary, mode=os.RTLD_NOLOAD)
        library.finalizePythonInterpreter.restype = None
    except (OSError, AttributeError):  # not loaded from there (a build), or not pythonfmu's
        return False
    if not _GUARDED:
        atexit.register(_release)
    _GUARDED[binary] = library
    return True


def _release() -> None:
    for library in _GUARDED.values():
        library.finalizePythonInterpreter()
