"""Controllers of your own, named where a built-in's name goes: ``module:Class`` or
``path/to/file.py:Class``, with keyword arguments from a TOML table.

:func:`user_controller` turns a spec (or, for :func:`~mobman_pin.sweep.runner.sweep` and the
bench, a :class:`~mobman_pin.controllers.Controller` instance or a factory: a callable returning
one) into a :class:`UserController`: a value that says which code and which arguments make the
controller (its source file and the local modules it imports, by the digest of their syntax
trees, :mod:`mobman_pin.sim.code_digest`), and builds a fresh instance per run:
``Class(robot=robot, **kwargs)`` when the constructor takes ``robot`` (the controllers' nominal
:class:`~mobman_pin.robot.model.MobileManipulator`), else ``Class(**kwargs)``. A file is loaded
by path with importlib (once per content: a changed file is another module), a module by
``importlib.import_module``; a file loads with its folder first on the import path, as when
Python runs it. The digest is compared with the expected one before the code is imported.
A user controller runs on the hybrid engine (the Python loop on
the compiled plant, :mod:`mobman_pin.sim.loop`).

Every way a spec can be wrong is one :class:`~mobman_pin.errors.ParameterError` naming it: a
missing file or module, no such class, a class that is not a Controller, a constructor that
raises; and :func:`guarded` names the class when its ``compute`` (or ``reset``) raises at run
time.

A TOML file of arguments (``--controller-args FILE``) holds one table per controller, named by
its class (or its ``name``)::

    [JointPD]
    kp = 80.0   # [N/m, N m/rad]
    kd = 8.0    # [N s/m, N m s/rad]
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import functools
import importlib
import importlib.util
import inspect
import json
import re
import sys
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from mobman_pin._reading import load_toml
from mobman_pin.errors import MobmanError, ParameterError, UserCodeError
from mobman_pin.robot.params import MAX_PARAMS_BYTES
from mobman_pin.sim.code_digest import code_digest, local_module_names

__all__ = ["add_controller_args_option",
           "UserController", "is_spec", "parse_spec", "identify", "load_class",
           "user_controller", "stored_as", "MAX_ARGS_BYTES",
           "load_controller_args", "check_tables_used", "guarded"]

_SPEC_FORM = "module:Class or path/to/file.py:Class"
#: A user controller's name as rows, folders and tables show it.
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")
#: Largest keyword-argument table of one user controller, as canonical JSON [bytes]: a sixteenth
#: of the cap under which a sweep's rows and sweep.json are read back (1 MiB).
MAX_ARGS_BYTES = 1 << 16
#: Loaded files: (absolute path, digest) -> module (a changed file loads as another module).
_LOADED: dict[tuple[str, str], Any] = {}


def is_spec(text: object) -> bool:
    """Whether ``text`` names a user controller (``source:Class``), not a built-in."""
    return isinstance(text, str) and ":" in text


def check_built_in(name: str, field: str = "controller") -> str:
    """``name`` if it is a built-in controller, else a ParameterError listing the built-ins,
    the case they are spelt in and the form of one's own controller."""
    from mobman_pin.controllers import CONTROLLERS

    if name not in CONTROLLERS:
        near = next((c for c in CONTROLLERS if c == name.strip().lower()), None)
        raise ParameterError(field, name, f"one of {', '.join(CONTROLLERS)} (lower case), or "
                             f"your own: {_SPEC_FORM}",
                             hint=f"did you mean {near}?" if near else "")
    return name


def parse_spec(text: str) -> tuple[str, str]:
    """(source, class name) of ``module:Class`` or ``path/to/file.py:Class`` (split at the
    last colon); a ParameterError naming ``controller`` otherwise."""
    source, _, name = text.strip().rpartition(":")
    if not source or not name.isidentifier():
        raise ParameterError("controller", text, _SPEC_FORM)
    return source, name


def _is_path(source: str) -> bool:
    return source.endswith(".py") or "/" in source


def _file_digest_of(path: Path, spec: str) -> str:
    """:func:`~mobman_pin.sim.code_digest.code_digest` of the file ``path`` (and the local
    modules it imports), read without running it; a ParameterError naming the spec."""
    try:
        return code_digest(path)
    except ParameterError as exc:
        raise ParameterError("controller", spec, _SPEC_FORM, hint=f"no readable file {path}: "
                             f"expected {exc.allowed}" + (f", {exc.hint}" if exc.hint else "")
                             ) from None


@contextlib.contextmanager
def _script_path(path: Path) -> Iterator[None]:
    """The file's folder first on the import path while it loads (as when Python runs a
    script), and the local modules it imports loaded afresh (an edited helper is new code)."""
    for name in local_module_names(path):  # another folder's module of that name, or older
        if not _installed(sys.modules.get(name)):
            sys.modules.pop(name, None)
    sys.path.insert(0, str(path.parent))
    try:
        yield
    finally:
        with contextlib.suppress(ValueError):
            sys.path.remove(str(path.parent))


def _installed(module: Any) -> bool:
    """Whether ``module`` is Python's own or an installed package's (never unloaded for a
    user's file of the same name: numpy.py beside a controller leaves numpy loaded)."""
    if module is None:
        return False
    file = getattr(module, "__file__", None)
    return not file or _installed_file(file)  # no file: built in


@functools.lru_cache(maxsize=256)
def _installed_file(file: str) -> bool:
    """Whether ``file`` lies in Python's or an installed package's folders, or this package."""
    import site
    import sysconfig

    roots = {sys.prefix, sys.base_prefix, sys.exec_prefix, *site.getsitepackages(),
             *sysconfig.get_paths().values(), str(Path(__file__).resolve().parents[1])}
    return any(Path(file).resolve().is_relative_to(Path(root).resolve()) for root in roots)


def _load_file(path: Path, spec: str, digest: str) -> Any:
    """The module of the file ``path`` whose code has ``digest`` (checked before: loaded once
    per digest, so a changed file, or a changed helper it imports, is another module)."""
    key = (str(path), digest)
    if key not in _LOADED:
        name = f"_mobman_user_{re.sub(r'[^A-Za-z0-9_]', '_', path.stem)}_{digest[:12]}"
        module_spec = importlib.util.spec_from_file_location(name, path)
        if module_spec is None or module_spec.loader is None:
            raise ParameterError("controller", spec, _SPEC_FORM,
                                 hint=f"{path} cannot be imported as Python")
        module = importlib.util.module_from_spec(module_spec)
        sys.modules[name] = module  # dataclasses and pickling look their module up there
        try:
            with _script_path(path):
                module_spec.loader.exec_module(module)
        except Exception as exc:
            del sys.modules[name]
            raise UserCodeError("controller", spec, "a file that imports", hint=f"importing "
                                f"{path.name} raised {type(exc).__name__}: {exc}") from exc
        helpers = (sys.modules.get(n) for n in local_module_names(path))
        for local in (module, *(m for m in helpers if m is not None and not _installed(m))):
            with contextlib.suppress(Exception):  # its classes and its local modules cross
                import cloudpickle  # to Dask's workers by value (cloudpickle comes with Dask)

                cloudpickle.register_pickle_by_value(local)
        _LOADED[key] = module
    return _LOADED[key]


def _load_module(source: str, spec: str) -> Any:
    try:
        return importlib.import_module(source)
    except ModuleNotFoundError as exc:
        raise ParameterError("controller", spec, _SPEC_FORM,
                             hint=f"no module named {exc.name or source}") from None
    except Exception as exc:
        raise ParameterError("controller", spec, "a module that imports", hint=f"importing "
                             f"{source} raised {type(exc).__name__}: {exc}") from None


def identify(spec: str) -> tuple[str, str, str]:
    """(source, class name, digest) of ``spec`` without running its code: the file's absolute
    path or the module's name, and :func:`~mobman_pin.sim.code_digest.code_digest` of its
    source file ("" for a module without one). A module's file is found by
    ``importlib.util.find_spec`` (which imports the packages above a dotted module)."""
    source, name = parse_spec(spec)
    if _is_path(source):
        path = Path(source).expanduser().resolve()
        return str(path), name, _file_digest_of(path, spec)
    try:
        found = importlib.util.find_spec(source)
    except (ImportError, ValueError):
        found = None
    except Exception as exc:
        raise ParameterError("controller", spec, "a module that imports", hint=f"importing "
                             f"{source} raised {type(exc).__name__}: {exc}") from None
    if found is None:
        raise ParameterError("controller", spec, _SPEC_FORM, hint=f"no module named {source}")
    origin = found.origin if found.has_location and found.origin else None
    return source, name, (_file_digest_of(Path(origin), spec)
                          if origin and origin.endswith(".py") else "")


def load_class(spec: str, digest: str | None = None) -> tuple[type, str, str]:
    """The Controller subclass that ``spec`` names, its source (the file's absolute path or the
    module's name) and its digest (:func:`identify`). With ``digest``, the code is compared
    with it before it is imported: another digest is a ParameterError, the code never run."""
    from mobman_pin.controllers import Controller

    source, name, found = identify(spec)
    if digest is not None and found != digest:
        raise ParameterError("controller", spec, f"the code of digest {digest[:12]}... this "
                             "run was started with", hint=f"it now has {found[:12]}...: the "
                             "file (or a local module it imports) changed; sweep into a new "
                             "folder")
    if _is_path(source):
        module, where = _load_file(Path(source), spec, found), Path(source).name
    else:
        module, where = _load_module(source, spec), f"module {source}"
    cls = getattr(module, name, None)
    if cls is None:
        defined = sorted(k for k, v in vars(module).items() if isinstance(v, type)
                         and issubclass(v, Controller) and v.__module__ == module.__name__)
        raise ParameterError("controller", spec, _SPEC_FORM, hint=f"{where} has no class "
                             f"{name}" + (f"; it defines {', '.join(defined)}" if defined
                                          else ""))
    if not (isinstance(cls, type) and issubclass(cls, Controller)):
        raise ParameterError("controller", spec, "a subclass of mobman_pin.Controller",
                             hint=f"{name} in {where} is a {type(cls).__name__}"
                             if not isinstance(cls, type) else f"{name} does not derive "
                             "from mobman_pin.Controller")
    if inspect.isabstract(cls):
        raise ParameterError("controller", spec, "a Controller that implements compute",
                             hint=f"{name} is abstract")
    return cls, source, found


class _Shipped:
    """A factory as cloudpickle bytes: Dask pickles task arguments with plain pickle first,
    which would send a class of a file loaded here by reference (a module the workers cannot
    import); cloudpickle sends it by value (:func:`_load_file` registers those modules)."""

    def __init__(self, factory: Callable[..., Any]) -> None:
        import cloudpickle

        self.takes_robot = _takes_robot(factory)
        self.blob = cloudpickle.dumps(factory)

    def __call__(self, **kwargs: Any) -> Any:
        import cloudpickle

        return cloudpickle.loads(self.blob)(**kwargs)


def _takes_robot(factory: Callable[..., Any]) -> bool:
    if isinstance(factory, _Shipped):
        return factory.takes_robot
    try:
        return "robot" in inspect.signature(factory).parameters
    except (TypeError, ValueError):
        return False


def _label(cls: type) -> str:
    """The name a user controller shows: its class's ``name`` unless that is the base's or a
    built-in's (a subclass of PDLike inherits "pd"), else the class's own name."""
    from mobman_pin.controllers import CONTROLLERS, Controller

    name = getattr(cls, "name", None)
    if not isinstance(name, str) or name in (Controller.name, *CONTROLLERS) \
            or not _NAME.fullmatch(name):
        name = cls.__name__
    return name


def _json_args(spec: str, kwargs: Mapping[str, Any]) -> str:
    """The arguments as canonical JSON, at most :data:`MAX_ARGS_BYTES` (a sweep stores them in
    sweep.json and every row, which are read back under a cap: refused before any run)."""
    try:
        text = json.dumps(dict(kwargs), sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ParameterError("controller_args", spec, "keyword arguments of numbers, strings, "
                             "lists and tables (as TOML has them)", hint=str(exc)) from None
    if len(text.encode()) > MAX_ARGS_BYTES:
        raise ParameterError("controller_args", spec, f"a table of at most {MAX_ARGS_BYTES} "
                             "bytes as JSON (a sweep stores it in sweep.json and every row)",
                             hint=f"it has {len(text.encode())}; keep large data in a file "
                             "the controller reads")
    return text


@dataclasses.dataclass(frozen=True)
class UserController:
    """A user's controller: which code and arguments make it, and how to build one per run.

    Attributes:
        name: what rows, folders and tables call it (the class's ``name``, else its class name).
        spec: ``/absolute/path/file.py:Class`` or ``module:Class`` for a spec; for a factory or
            an instance, ``module:qualname`` of what was given (a label: it is not reloaded).
        class_name: the Controller subclass.
        digest: :func:`~mobman_pin.sim.code_digest.code_digest` of the class's source file
            and the local modules it imports ("" when it has none).
        args: the keyword arguments as canonical JSON (``"null"`` for a factory: its arguments
            are inside it; a ``functools.partial``'s keywords are shown).
        kind: ``"spec"`` (the class is loaded from ``spec`` in each process, its code checked
            against ``digest`` before it is imported) or ``"factory"`` (``factory`` is
            called; shipped to Dask's workers with cloudpickle).
        factory: the callable returning a fresh Controller (kind factory), else None.
    """

    name: str
    spec: str
    class_name: str
    digest: str
    args: str = "{}"
    kind: str = "spec"
    factory: Callable[..., Any] | None = dataclasses.field(default=None, compare=False,
                                                           repr=False)

    @property
    def kwargs(self) -> dict[str, Any]:
        value = json.loads(self.args)
        return value if isinstance(value, dict) else {}

    def record(self) -> dict[str, str]:
        """What a sweep stores of it (sweep.json): spec, class, digest, arguments, kind."""
        return {"spec": self.spec, "class": self.class_name, "digest": self.digest,
                "args": self.args, "kind": self.kind}

    @classmethod
    def from_record(cls, name: str, record: Mapping[str, Any]) -> UserController:
        """The controller a sweep stored (:meth:`record`); a factory's cannot be built."""
        keys = ("spec", "class", "digest", "args", "kind")
        if not isinstance(record, Mapping) or sorted(record) != sorted(keys) \
                or not all(isinstance(record[k], str) for k in keys) \
                or record["kind"] not in ("spec", "factory") or not _NAME.fullmatch(name):
            raise ValueError(f"controller {name}: not a stored user controller")
        return cls(name, record["spec"], record["class"], record["digest"], record["args"],
                   record["kind"])

    def build(self, robot: Any) -> Any:
        """A fresh instance on the nominal model ``robot``; a ParameterError naming the
        controller when its file changed, its constructor raises or it returns no Controller."""
        from mobman_pin.controllers import Controller

        if self.kind == "spec":
            cls, _, _ = load_class(self.spec, self.digest)
            factory, kwargs = cls, self.kwargs
        elif self.factory is not None:
            factory, kwargs = self.factory, {}
        else:
            raise ParameterError("controller", self.spec, "a controller given by spec "
                                 "(module:Class or file.py:Class)", hint="a factory or "
                                 "instance is not stored; pass it again to sweep()")
        call = f"{self.class_name}({', '.join(f'{k}={v!r}' for k, v in kwargs.items())})"
        given = {"robot": robot, **kwargs} if _takes_robot(factory) else dict(kwargs)
        if self.kind == "spec":  # arguments that do not fit the class are bad input
            try:
                inspect.signature(factory).bind(**given)
            except TypeError as exc:
                raise ParameterError("controller", self.spec, "a constructor that accepts "
                                     "these arguments", hint=f"{call}: {exc}") from None
            except ValueError:  # no signature to check: the call says
                pass
        try:
            made = factory(**given)
        except MobmanError:
            raise
        except Exception as exc:
            raise UserCodeError("controller", self.spec, "a constructor that accepts these "
                                "arguments", hint=f"{call} raised {type(exc).__name__}: "
                                f"{exc}") from exc
        if not isinstance(made, Controller):
            raise ParameterError("controller", self.spec, "a factory that returns a "
                                 "mobman_pin.Controller", hint=f"it returned a "
                                 f"{type(made).__name__}")
        return made


def user_controller(given: Any, kwargs: Mapping[str, Any] | None = None, *,
                    robot: Any = None) -> UserController:
    """A :class:`UserController` from a spec string (with ``kwargs``), a Controller instance
    (each run gets a deep copy: a fresh state) or a factory (a callable returning one).

    With ``robot`` (the nominal model) one instance is built here, so that a constructor that
    raises fails now, before any run; a factory's class is known only from that instance.
    """
    from mobman_pin.controllers import Controller

    if isinstance(given, str):
        cls, source, digest = load_class(given)
        user = UserController(_label(cls), f"{source}:{cls.__name__}", cls.__name__, digest,
                              _json_args(given, kwargs or {}))
        if robot is not None:
            user.build(robot)
        return user
    if kwargs:
        raise ParameterError("controller_args", dict(kwargs), "none for a Controller instance "
                             "or factory (it holds its own arguments)")
    if isinstance(given, Controller):
        factory: Callable[..., Any] = functools.partial(copy.deepcopy, given)
        sample, what = given, type(given)
    elif callable(given):
        factory, what = given, given
        sample = None
    else:
        raise ParameterError("controllers", type(given).__name__, "a built-in name, "
                             f"{_SPEC_FORM}, a Controller instance or a factory")
    if sample is None:
        probe = UserController("factory", _qualified(what), "?", "", "null", "factory", factory)
        sample = probe.build(robot)
    cls = type(sample)
    args = ("null" if not isinstance(given, functools.partial)
            else _json_args(_qualified(given), given.keywords))
    try:
        shipped: Callable[..., Any] = _Shipped(factory)
    except Exception as exc:
        raise ParameterError("controllers", _qualified(what), "a factory Dask can ship to its "
                             "workers (picklable with cloudpickle)",
                             hint=f"{type(exc).__name__}: {exc}") from None
    return UserController(_label(cls), _qualified(what), cls.__name__, _class_digest(cls),
                          args, "factory", shipped)


def stored_as(spec: str, stored: Sequence[UserController], *, required: bool = False
              ) -> UserController | None:
    """The stored user controller (of a folder: sweep.json) that ``spec``, given on this
    command line, is: same source and class, its code's digest compared *before* the code is
    imported. A stored one of that source with another digest is one line naming both; with
    ``required``, so is a spec the folder holds no controller of (a folder's own specs are
    never loaded: only the user's)."""
    source, name, digest = identify(spec)
    given = f"{source}:{name}"
    match = next((u for u in stored if u.kind == "spec" and u.spec == given), None)
    if match is None and required:
        held = ", ".join(f"{u.name} = {u.spec}" for u in stored if u.kind == "spec")
        raise ParameterError("controller", spec, "a user controller of this folder ("
                             + (held or "it holds none") + ")", hint=f"{given} computed none "
                             "of its rows")
    if match is not None and match.digest != digest:
        raise ParameterError("controller", spec, f"the code of digest {match.digest[:12]}... "
                             f"that computed the folder's {match.name}", hint=f"{given} now "
                             f"has {digest[:12]}...: it (or a local module it imports) changed")
    return match


def _qualified(obj: Any) -> str:
    """``module:qualname`` of a factory or class (a file loaded here: ``path.py:qualname``)."""
    target = obj.func if isinstance(obj, functools.partial) else obj
    module = getattr(target, "__module__", None) or "?"
    loaded = sys.modules.get(module)
    if module.startswith("_mobman_user_") and getattr(loaded, "__file__", None):
        module = loaded.__file__
    return f"{module}:{getattr(target, '__qualname__', type(target).__name__)}"


def _class_digest(cls: type) -> str:
    try:
        file = inspect.getsourcefile(cls)
    except TypeError:
        file = None
    return code_digest(file) if file and Path(file).is_file() else ""


def load_controller_args(path: str | Path | None) -> dict[str, dict[str, Any]]:
    """The tables of a ``--controller-args`` TOML file: controller (class or name) ->
    keyword arguments. None: no file, no arguments."""
    if path is None:
        return {}
    file = Path(path)
    data = load_toml(file, field="controller-args", limit=MAX_PARAMS_BYTES)  # bounded (issue 19)
    for key, table in data.items():
        if not isinstance(table, dict):
            raise ParameterError(f"{file.name}: {key}", table, f"a table [{key}] of keyword "
                                 "arguments of the controller class " + key)
    return data


def check_tables_used(tables: Mapping[str, Mapping[str, Any]], specs: Sequence[Any]) -> None:
    """Every table of a ``--controller-args`` file names one of the user controllers given by
    ``module:Class`` / ``file.py:Class`` (by spec or class name): a table for a built-in or a
    misspelt class would otherwise be silently ignored (the built-ins take ``--gains``)."""
    given = [spec for spec in specs if isinstance(spec, str) and is_spec(spec)]
    known = set(given) | {parse_spec(spec)[1] for spec in given}
    for key in tables:
        if key not in known:
            raise ParameterError("controller-args", f"[{key}]", "tables named after a "
                                 "controller given as module:Class or file.py:Class ("
                                 + (", ".join(sorted(known)) or "none given") + "); the "
                                 "built-in controllers take --gains")


def args_for(spec: str, tables: Mapping[str, Mapping[str, Any]]) -> dict[str, Any]:
    """The keyword arguments of ``spec`` in ``tables`` (by its class name, or the spec)."""
    _, name = parse_spec(spec)
    return dict(tables.get(spec, tables.get(name, {})))


@contextlib.contextmanager
def guarded(user: UserController) -> Iterator[None]:
    """Runs the body; an exception raised in the user's source file (``compute``, ``reset``)
    becomes one ParameterError naming the class, the method, the line and the time."""
    try:
        yield
    except MobmanError:
        raise
    except Exception as exc:
        frames = [f for f in traceback.extract_tb(exc.__traceback__)
                  if user.digest and Path(f.filename).is_file()
                  and _same_file(f.filename, user)]
        called = isinstance(exc, TypeError) and str(exc).startswith(f"{user.class_name}.")
        if not frames and not called:
            raise
        where = (f"{user.class_name} was called with the interface's arguments and raised"
                 if not frames else f"{user.class_name}.{frames[-1].name} raised")
        line = f" ({Path(frames[-1].filename).name}, line {frames[-1].lineno})" if frames else ""
        raise UserCodeError(f"controller {user.name}", user.spec, "a controller whose "
                            "compute returns tau", hint=f"{where} {type(exc).__name__}: "
                            f"{exc}{line}") from exc


@functools.lru_cache(maxsize=64)
def _file_digest(filename: str) -> str:
    if _installed_file(filename):  # numpy's, Pinocchio's, this package's: never the user's
        return ""
    try:
        return code_digest(filename)
    except ParameterError:
        return ""


@functools.lru_cache(maxsize=64)
def _spec_file(spec: str) -> str:
    """The resolved source file a spec (or a factory's ``module:qualname`` label) names, or
    ""; a module's found without importing it (it is loaded already when its code ran)."""
    source = spec.rpartition(":")[0]
    if _is_path(source):
        return str(Path(source).resolve())
    module = sys.modules.get(source)
    file = getattr(module, "__file__", None)
    return str(Path(file).resolve()) if file else ""


def _same_file(filename: str, user: UserController) -> bool:
    """Whether a traceback's ``filename`` is the user controller's source file."""
    return str(Path(filename).resolve()) == _spec_file(user.spec) \
        or _file_digest(filename) == user.digest


def add_controller_args_option(parser: Any) -> None:
    """``--controller-args FILE`` on a command line (run, compare, sweep, bench): the TOML file
    of the user controllers' keyword arguments, one table per class."""
    parser.add_argument("--controller-args", default=None, metavar="FILE",
                        help="TOML file of your controllers' keyword arguments, a table per "
                             "class ([JointPD] kp = 80.0); a class whose constructor takes "
                             "`robot` is given the nominal model too")
