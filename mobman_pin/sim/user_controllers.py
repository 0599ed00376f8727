"""Controllers of your own, named where a built-in's name goes: ``module:Class`` or
``path/to/file.py:Class``, with keyword arguments from a TOML table.

:func:`user_controller` turns a spec (or, for :func:`~mobman_pin.sweep.runner.sweep` and the
bench, a :class:`~mobman_pin.controllers.Controller` instance or a factory: a callable returning
one) into a :class:`UserController`: a value that says which code and which arguments make the
controller (the class's source file by its SHA-256), and builds a fresh instance per run:
``Class(robot=robot, **kwargs)`` when the constructor takes ``robot`` (the controllers' nominal
:class:`~mobman_pin.robot.model.MobileManipulator`), else ``Class(**kwargs)``. A file is loaded
by path with importlib (once per content: a changed file is another module), a module by
``importlib.import_module``. A user controller runs on the hybrid engine (the Python loop on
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
import hashlib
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

from mobman_pin._reading import load_toml, read_bytes
from mobman_pin.errors import MobmanError, ParameterError
from mobman_pin.robot.params import MAX_PARAMS_BYTES

__all__ = ["add_controller_args_option",
           "UserController", "is_spec", "parse_spec", "load_class", "user_controller",
           "load_controller_args", "check_tables_used", "guarded"]

_SPEC_FORM = "module:Class or path/to/file.py:Class"
#: A user controller's name as rows, folders and tables show it.
_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9_.+-]*")
#: Loaded files: (absolute path, SHA-256) -> module (a changed file loads as another module).
_LOADED: dict[tuple[str, str], Any] = {}


def is_spec(text: object) -> bool:
    """Whether ``text`` names a user controller (``source:Class``), not a built-in."""
    return isinstance(text, str) and ":" in text


def parse_spec(text: str) -> tuple[str, str]:
    """(source, class name) of ``module:Class`` or ``path/to/file.py:Class`` (split at the
    last colon); a ParameterError naming ``controller`` otherwise."""
    source, _, name = text.strip().rpartition(":")
    if not source or not name.isidentifier():
        raise ParameterError("controller", text, _SPEC_FORM)
    return source, name


def _is_path(source: str) -> bool:
    return source.endswith(".py") or "/" in source


def _sha256(path: Path) -> str:
    """SHA-256 (hex) of a controller's source file, read boundedly (a regular file)."""
    return hashlib.sha256(read_bytes(path, field="controller", limit=MAX_PARAMS_BYTES)
                          ).hexdigest()


def _load_file(path: Path, spec: str) -> tuple[Any, str]:
    """The module of the file ``path`` as it is now, and its SHA-256."""
    try:
        digest = _sha256(path)
    except ParameterError as exc:
        raise ParameterError("controller", spec, _SPEC_FORM, hint=f"no readable file {path}: "
                             f"expected {exc.allowed}" + (f", {exc.hint}" if exc.hint else "")
                             ) from None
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
            module_spec.loader.exec_module(module)
        except Exception as exc:
            del sys.modules[name]
            raise ParameterError("controller", spec, "a file that imports", hint=f"importing "
                                 f"{path.name} raised {type(exc).__name__}: {exc}") from None
        with contextlib.suppress(Exception):  # its classes cross to Dask's workers by value
            import cloudpickle

            cloudpickle.register_pickle_by_value(module)
        _LOADED[key] = module
    return _LOADED[key], digest


def _load_module(source: str, spec: str) -> Any:
    try:
        return importlib.import_module(source)
    except ModuleNotFoundError as exc:
        raise ParameterError("controller", spec, _SPEC_FORM,
                             hint=f"no module named {exc.name or source}") from None
    except Exception as exc:
        raise ParameterError("controller", spec, "a module that imports", hint=f"importing "
                             f"{source} raised {type(exc).__name__}: {exc}") from None


def load_class(spec: str) -> tuple[type, str, str]:
    """The Controller subclass that ``spec`` names, its source (the file's absolute path or the
    module's name) and its source file's SHA-256 (hex; "" for a module without a file)."""
    from mobman_pin.controllers import Controller

    source, name = parse_spec(spec)
    if _is_path(source):
        path = Path(source).expanduser().resolve()
        module, digest = _load_file(path, spec)
        source, where = str(path), path.name
    else:
        module = _load_module(source, spec)
        file = getattr(module, "__file__", None)
        digest, where = (_sha256(Path(file)) if file else ""), f"module {source}"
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
    return cls, source, digest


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
    try:
        return json.dumps(dict(kwargs), sort_keys=True, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ParameterError("controller_args", spec, "keyword arguments of numbers, strings, "
                             "lists and tables (as TOML has them)", hint=str(exc)) from None


@dataclasses.dataclass(frozen=True)
class UserController:
    """A user's controller: which code and arguments make it, and how to build one per run.

    Attributes:
        name: what rows, folders and tables call it (the class's ``name``, else its class name).
        spec: ``/absolute/path/file.py:Class`` or ``module:Class`` for a spec; for a factory or
            an instance, ``module:qualname`` of what was given (a label: it is not reloaded).
        class_name: the Controller subclass.
        digest: SHA-256 (hex) of the class's source file ("" when it has none).
        args: the keyword arguments as canonical JSON (``"null"`` for a factory: its arguments
            are inside it; a ``functools.partial``'s keywords are shown).
        kind: ``"spec"`` (the class is loaded from ``spec`` in each process, checked against
            ``digest``) or ``"factory"`` (``factory`` is called; shipped to Dask's workers with
            cloudpickle).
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
            cls, _, digest = load_class(self.spec)
            if digest != self.digest:
                raise ParameterError("controller", self.spec, f"the file of SHA-256 "
                                     f"{self.digest[:12]}... this run was started with",
                                     hint=f"it now has {digest[:12]}...: the file changed; "
                                     "sweep into a new folder")
            factory, kwargs = cls, self.kwargs
        elif self.factory is not None:
            factory, kwargs = self.factory, {}
        else:
            raise ParameterError("controller", self.spec, "a controller given by spec "
                                 "(module:Class or file.py:Class)", hint="a factory or "
                                 "instance is not stored; pass it again to sweep()")
        call = f"{self.class_name}({', '.join(f'{k}={v!r}' for k, v in kwargs.items())})"
        try:
            made = factory(robot=robot, **kwargs) if _takes_robot(factory) else factory(**kwargs)
        except MobmanError:
            raise
        except Exception as exc:
            raise ParameterError("controller", self.spec, "a constructor that accepts these "
                                 "arguments", hint=f"{call} raised {type(exc).__name__}: "
                                 f"{exc}") from None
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
    return _sha256(Path(file)) if file and Path(file).is_file() else ""


def load_controller_args(path: str | Path | None) -> dict[str, dict[str, Any]]:
    """The tables of a ``--controller-args`` TOML file: controller (class or name) ->
    keyword arguments. None: no file, no arguments."""
    if path is None:
        return {}
    file = Path(path)
    data = load_toml(file, field="controller-args", limit=MAX_PARAMS_BYTES)  # bounded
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
        if not frames:
            raise
        last = frames[-1]
        raise ParameterError(f"controller {user.name}", user.spec, "a controller whose "
                             "compute returns tau", hint=f"{user.class_name}.{last.name} raised "
                             f"{type(exc).__name__}: {exc} ({Path(last.filename).name}, line "
                             f"{last.lineno})") from None


@functools.lru_cache(maxsize=64)
def _file_digest(filename: str) -> str:
    try:
        return _sha256(Path(filename))
    except ParameterError:
        return ""


def _same_file(filename: str, user: UserController) -> bool:
    return _file_digest(filename) == user.digest


def add_controller_args_option(parser: Any) -> None:
    """``--controller-args FILE`` on a command line (run, compare, sweep, bench): the TOML file
    of the user controllers' keyword arguments, one table per class."""
    parser.add_argument("--controller-args", default=None, metavar="FILE",
                        help="TOML file of your controllers' keyword arguments, a table per "
                             "class ([JointPD] kp = 80.0); a class whose constructor takes "
                             "`robot` is given the nominal model too")
