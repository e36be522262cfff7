"""One decorator for the numerical core: every equation is written once, as a *kernel*.

A kernel is a plain Python function in the subset numba compiles (float64 arrays, scalars,
tuples and the core's named tuples; no dataclasses, Optionals or other Python objects).
``@kernel`` compiles it with numba (``njit``, cached on disk, numpy's error model, no fast-math)
so the engine, the plant node and the controller node all run the same machine code; the typed
adapters (``VehicleParams``, ``ControllerConfig``, ``Observation``, ...) sit on top.

The same source also runs interpreted:

* with ``NUMBA_DISABLE_JIT=1``, or when numba is not installed, ``@kernel`` returns the function
  itself: the whole core is plain Python;
* in a normal process, ``@kernel`` returns a stand-in and numba is imported only when a kernel
  is first called (or ``load()`` is): commands that only parse their arguments never load it.
  Then every kernel gets its numba dispatcher, put in the stand-in's place in the modules that
  hold it; the compiled code is the same as when numba was imported up front;
* ``interpreted(fn)`` returns ``fn``'s interpreted twin: the kernel modules
  are executed once more from their own source files with ``@kernel`` as the identity, and every
  reference from one kernel to another is pointed at its twin. ``--backend python`` runs that
  twin, and the tests hold compiled against interpreted on random inputs.

Compiled code is cached under ``cache_dir()`` in a folder named by a hash of the kernel
sources (``KERNEL_SOURCES``): numba checks only the timestamp of a function's own file, so an
edit to a kernel that others call would otherwise leave their cached code stale.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import shutil
import sys
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., Any])

PACKAGE_ROOT = Path(__file__).resolve().parents[1]  # tiltrotor_ros/
# Every file that defines a kernel or a kernel's argument type, relative to the package root. A
# test checks that each module registering a kernel is listed, so the cache key cannot silently
# miss one. (A change of an argument's type or layout is a cache miss by itself.)
KERNEL_SOURCES: tuple[str, ...] = (
    "core/jit.py",
    "core/params.py",
    "core/state.py",
    "core/model.py",
    "core/integrators.py",
    "core/plant.py",
    "core/linalg4.py",
    "core/decoupling.py",
    "core/decouplers.py",
    "core/controller.py",
    "core/references.py",
    "gaits/schedule.py",
    "engine/loop.py",
)
CACHE_KEEP = 3  # cache folders of older sources kept beside the current one


def _jit_wanted() -> bool:
    """Whether ``@kernel`` compiles: numba is installed and ``NUMBA_DISABLE_JIT`` is unset or 0
    (read as numba reads it), decided without importing numba."""
    if importlib.util.find_spec("numba") is None:
        return False
    try:
        return not int(os.environ.get("NUMBA_DISABLE_JIT", "0") or 0)
    except ValueError:  # numba ignores a value it cannot read (and warns)
        return True


ENABLED = _jit_wanted()

numba: Any = None  # the numba module, once loaded (``load``)
_numba_config: Any = None
_Dispatcher: Any = ()  # numba's CPUDispatcher, once loaded (``()``: isinstance is always False)

_registered: list[str] = []  # kernel modules, in import order (dependencies first)
NEW_CACHE = False  # True when this process made the cache folder: every kernel compiles first
_twin_build = False  # True while the interpreted twins are executed


def sources_hash() -> str:
    """Hash of every kernel source file, numba's version and Python's (the cache key)."""
    h = hashlib.sha256()
    version = getattr(load() if ENABLED else numba, "__version__", "-")
    h.update(f"{version} {sys.version}".encode())
    for rel in KERNEL_SOURCES:
        path = PACKAGE_ROOT / rel
        h.update(rel.encode())
        h.update(path.read_bytes() if path.exists() else b"<missing>")
    return h.hexdigest()[:16]


def cache_root() -> Path:
    """Where compiled kernels are kept: ``TILTROTOR_CACHE_DIR``, else ``NUMBA_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/tiltrotor_ros`` (``~/.cache/tiltrotor_ros``)."""
    for var in ("TILTROTOR_CACHE_DIR", "NUMBA_CACHE_DIR"):
        if os.environ.get(var):
            return Path(os.environ[var]) / ("" if var == "TILTROTOR_CACHE_DIR" else "tiltrotor_ros")
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "tiltrotor_ros"


def cache_dir() -> Path:
    return cache_root() / f"numba-{sources_hash()}"


def _use_cache_dir() -> None:
    """Point numba's cache at this source version's folder (before any kernel is compiled);
    on a new version, drop all but the newest ``CACHE_KEEP`` older folders."""
    path = cache_dir()
    try:
        fresh = not path.exists()
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return  # unwritable: numba's own default (next to the sources, or no cache)
    _numba_config.CACHE_DIR = str(path)
    global NEW_CACHE
    NEW_CACHE = fresh
    if fresh:
        old = sorted(
            (p for p in path.parent.glob("numba-*") if p != path),
            key=lambda p: p.stat().st_mtime,
            reverse=True,
        )
        for p in old[CACHE_KEEP:]:
            shutil.rmtree(p, ignore_errors=True)


class _Kernel:
    """A kernel before numba is loaded: calling it (or ``load()``) imports numba, makes every
    kernel's dispatcher (``numba.njit``, the flags of ``_njit``) and puts the dispatchers in
    place of these stand-ins in the modules that hold them, so that compiled callers find
    compiled callees. Until then, importing the core costs no numba (the command line's parsers
    import it for the declared fields)."""

    def __init__(self, fn: Callable[..., Any]) -> None:
        self.py_func = fn
        self._dispatcher: Any = None
        for k in ("__module__", "__name__", "__qualname__", "__doc__"):  # as functools.wraps
            setattr(self, k, getattr(fn, k, None))

    def __call__(self, *args: Any, **kw: Any) -> Any:
        d = self._dispatcher
        if d is None:
            load()
            d = self._dispatcher
        return d(*args, **kw)

    def __repr__(self) -> str:
        return f"<kernel {self.py_func.__module__}.{self.py_func.__qualname__} (numba not loaded)>"


_pending: list[_Kernel] = []  # stand-ins made before numba was loaded


def _njit(fn: Callable[..., Any]) -> Any:
    # numpy's error model: x / 0 is inf or nan as IEEE 754 and numpy scalars have it (the twin's
    # arithmetic), not a ZeroDivisionError out of the middle of a flight; the loop reports the
    # non-finite state as its status. (Python's model raised for absurd inputs, e.g. K_f = 1e100.)
    return numba.njit(cache=True, error_model="numpy")(fn)


def load() -> Any:
    """Import numba (once), point its cache at ``cache_dir()`` and make the dispatcher of every
    kernel defined so far; returns the numba module (None when the JIT is off). Compiling (or
    loading from the cache) still happens per signature, on a kernel's first call."""
    global numba, _numba_config, _Dispatcher
    if not ENABLED:
        return None
    if numba is not None:
        return numba
    import numba as nb
    from numba.core import config
    from numba.core.registry import CPUDispatcher

    numba, _numba_config, _Dispatcher = nb, config, CPUDispatcher
    _use_cache_dir()
    stand_ins = {id(k): k for k in _pending}
    for k in _pending:
        k._dispatcher = _njit(k.py_func)
    _pending.clear()
    # Put each dispatcher where its stand-in was: the kernel modules (numba resolves a callee
    # through its caller's globals when it compiles) and every module of this project.
    for name, module in list(sys.modules.items()):
        if not (name in _registered or name.startswith(("tiltrotor_ros", "sim_node"))):
            continue
        d = getattr(module, "__dict__", None)
        if not d:
            continue
        for key, value in list(d.items()):
            if type(value) is _Kernel and id(value) in stand_ins:
                d[key] = value._dispatcher
    return numba


def loaded() -> bool:
    """Whether numba is imported in this process (a kernel has run compiled, or ``load()``)."""
    return numba is not None


def kernel(fn: F) -> F:
    """Compile ``fn`` with numba (cached); the identity when the JIT is off. Before numba is
    loaded this is a stand-in that loads it on first call (see ``_Kernel``)."""
    if _twin_build:
        return fn
    if fn.__module__ not in _registered:
        _registered.append(fn.__module__)
    if not ENABLED:
        return fn
    if numba is not None:
        return _njit(fn)  # type: ignore[no-any-return]
    k = _Kernel(fn)
    _pending.append(k)
    return k  # type: ignore[return-value]


def _kernel_py_func(value: object) -> Callable[..., Any] | None:
    """The Python function of a kernel (a stand-in or a dispatcher), else None."""
    if type(value) is _Kernel or isinstance(value, _Dispatcher):
        return value.py_func  # type: ignore[union-attr]
    return None


def registered_modules() -> tuple[str, ...]:
    """The modules that define kernels (imported so far), dependencies first."""
    return tuple(_registered)


def is_compiled(fn: object) -> bool:
    """True for a kernel that runs compiled (a dispatcher, or a stand-in that becomes one)."""
    return ENABLED and _kernel_py_func(fn) is not None


_twins: dict[str, types.ModuleType] = {}


def _build_twins() -> None:
    """Execute every kernel module again from its source with ``@kernel`` as the identity, then
    point each twin's references to kernels (and to kernel modules) at their twins."""
    global _twin_build
    todo = [m for m in _registered if m not in _twins]
    _twin_build = True
    try:
        for name in todo:
            real = sys.modules[name]
            spec = importlib.util.spec_from_file_location(name, real.__file__)
            assert spec is not None and spec.loader is not None
            twin = importlib.util.module_from_spec(spec)  # not put in sys.modules
            spec.loader.exec_module(twin)
            _twins[name] = twin
    finally:
        _twin_build = False
    for twin in _twins.values():
        for key, value in list(vars(twin).items()):
            py = _kernel_py_func(value)
            if py is not None:
                owner = _twins[py.__module__]
                setattr(twin, key, getattr(owner, py.__name__))
            elif isinstance(value, types.ModuleType) and value.__name__ in _twins:
                setattr(twin, key, _twins[value.__name__])


def interpreted(fn: F) -> F:
    """The interpreted twin of kernel ``fn`` (``fn`` itself when the JIT is off): the same
    source lines, run by the Python interpreter, calling only interpreted kernels."""
    if not ENABLED:
        return fn
    py = _kernel_py_func(fn)
    if py is None:
        raise TypeError(f"{fn!r} is not a kernel")
    if py.__module__ not in _twins:
        _build_twins()
    return getattr(_twins[py.__module__], py.__name__)
