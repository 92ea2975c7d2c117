"""Named kernel arguments: each module's arrays as one numba structref.

A compiled kernel that needs a module's data takes that module's bundle, one argument with named
fields (`sonar.dirs`, `knowledge.seen_at`, ...), instead of a run of positional arguments whose order
was the only contract. Each module defines its bundle next to the kernels that read it, in two statements:

    class SonarData(KernelData):
        FIELDS = ("dirs", "max_range", ...)

    make_sonar_data = bundle(SonarData)

`bundle` does the set-up once for every bundle class: it registers the numba type `SonarDataType` (a
`types.StructRef`, placed in the class's module), binds boxing, gives the class its cached constructor
(`_new_sonar_data`, also in that module) and returns the intrinsic `make_sonar_data(fields)` for kernels
that build bundles themselves (`perception._new_bundles`).

`SonarData.build(dirs=..., max_range=..., ...)` makes one: every field named, none missing. Arrays
are shared, not copied, so kernels update the owner's arrays in place. An object whose kernels read a
bundle keeps its validated fields (`kernel_fields = SonarData.values(...)`) and a `LazyBundle` as its
`kernel_data`: built on first use, unless a caller that builds several bundles in one compiled call
hands it in (`perception.Perception` makes its six in one, so the first run compiles one constructor,
not six). Bundles nest: a field may hold another bundle (`perception.PerceptionData` holds the others),
and the Python-to-kernel call pays for one bundle however deep. The constructor is a cached njit
function, so a bundle loads from numba's cache like the kernels (a `jitclass` does not). It fills the
bundle through `constructor`'s intrinsic, which writes every field in the caller's own code: numba's
structref constructor would compile a function of its own for each bundle type (about a tenth of a
second each on the first run). Copies and pickles rebuild the bundle from its fields.
"""

from __future__ import annotations

import re
import sys
import types as pytypes
from collections.abc import Callable
from typing import Any, ClassVar

from numba.core import cgutils, types
from numba.core.extending import intrinsic
from numba.experimental import structref
from numba.experimental.jitclass.base import imp_dtor

__all__ = ["KernelData", "LazyBundle", "bundle", "define", "constructor"]


class KernelData(structref.StructRefProxy):
    """Base of the bundles (see the module docstring); `FIELDS` names the fields in storage order."""

    FIELDS: ClassVar[tuple[str, ...]] = ()
    _new: ClassVar[Callable[..., KernelData]]

    @classmethod
    def values(cls, **fields: Any) -> tuple:
        """`fields` (exactly the names of `FIELDS`) as the tuple the constructors take."""
        if fields.keys() != set(cls.FIELDS):
            missing, extra = set(cls.FIELDS) - fields.keys(), fields.keys() - set(cls.FIELDS)
            raise TypeError(f"{cls.__name__}: missing fields {sorted(missing)}, unknown {sorted(extra)}")
        return tuple(fields[k] for k in cls.FIELDS)

    @classmethod
    def build(cls, **fields: Any) -> KernelData:
        """A bundle holding `fields` (exactly the names of `FIELDS`)."""
        return cls.from_values(cls.values(**fields))

    @classmethod
    def from_values(cls, values: tuple) -> KernelData:
        """A bundle of `values` (a `values(...)` tuple), by its own cached constructor."""
        return cls.adopt(cls._new(*values), values)

    @classmethod
    def adopt(cls, bundle: KernelData, values: tuple) -> KernelData:
        """`bundle`, made of `values` in a kernel, with its fields remembered (for copies and pickles)."""
        bundle._fields = values
        return bundle

    def __reduce__(self):
        return _rebuild, (type(self), dict(zip(self.FIELDS, self._fields)))


def _rebuild(cls: type[KernelData], fields: dict[str, Any]) -> KernelData:
    return cls.build(**fields)


class LazyBundle:
    """Descriptor for an owner's `kernel_data`: the `cls` bundle of the owner's `kernel_fields`, built on
    first read, or assigned by a caller that built it (with others) in one compiled call."""

    def __init__(self, cls: type[KernelData]):
        self.cls = cls

    def __get__(self, owner: Any, owner_type: type | None = None) -> Any:
        if owner is None:
            return self
        bundle = owner.__dict__.get("_kernel_data")
        if bundle is None:
            bundle = owner.__dict__["_kernel_data"] = self.cls.from_values(owner.kernel_fields)
        return bundle

    def __set__(self, owner: Any, bundle: KernelData) -> None:
        owner.__dict__["_kernel_data"] = bundle


def define(cls: type[KernelData], typeclass: type[types.StructRef], new: Callable[..., KernelData]) -> None:
    """Bind bundle class `cls` to its registered numba type class (boxing, unboxing) and its cached
    constructor `new` (an njit function returning `constructor(cls, typeclass)(fields)`)."""
    structref.define_boxing(typeclass, cls)
    cls._new = new


def constructor(cls: type[KernelData], typeclass: type[types.StructRef]):
    """A jit-code intrinsic `make(fields)`: a new `typeclass` instance holding the tuple `fields` in the
    order of `cls.FIELDS`, each field typed as its value (what `structref.define_constructor` makes, without
    compiling a function per bundle type)."""
    names = cls.FIELDS

    @intrinsic
    def make(typingctx, fields):
        if not isinstance(fields, types.BaseTuple) or len(fields) != len(names):
            return None
        inst_type = typeclass(list(zip(names, fields.types)))

        def codegen(context, builder, signature, args):
            # as numba.experimental.structref.new, then each field stored (and increfed) in place
            data_type = inst_type.get_data_type()
            alloc_type = context.data_model_manager[data_type].get_value_type()
            meminfo = context.nrt.meminfo_alloc_dtor(
                builder, context.get_constant(types.uintp, context.get_abi_sizeof(alloc_type)),
                imp_dtor(context, builder.module, inst_type))
            data_pointer = builder.bitcast(context.nrt.meminfo_data(builder, meminfo), alloc_type.as_pointer())
            builder.store(cgutils.get_null_value(alloc_type), data_pointer)
            data = cgutils.create_struct_proxy(data_type)(context, builder, ref=data_pointer)
            for k, (name, ty) in enumerate(zip(names, fields.types)):
                value = builder.extract_value(args[0], k)
                context.nrt.incref(builder, ty, value)
                setattr(data, name, value)
            inst = context.make_helper(builder, inst_type)
            inst.meminfo = meminfo
            return inst._getvalue()

        return inst_type(fields), codegen

    return make


def bundle(cls: type[KernelData]):
    """Set up bundle class `cls` (see the module docstring): register its numba type `<Name>Type`, bind
    boxing, give it its cached constructor `_new_<name>` (both placed in `cls`'s module, where numba's cache
    and pickles find them by name) and return the intrinsic `make(fields)` (`constructor(cls, <Name>Type)`)."""
    from .jit import njit

    module = sys.modules[cls.__module__]
    name = cls.__name__
    typeclass = structref.register(type(f"{name}Type", (types.StructRef,), {
        "__module__": cls.__module__, "__qualname__": f"{name}Type", "__doc__": f"numba type of `{name}`."}))
    make = constructor(cls, typeclass)
    # the constructor's code, as its own function of `cls`'s module: numba keys its cache by that module's
    # file (so an edit of the FIELDS there recompiles it) and the function's name
    new_name = "_new_" + re.sub(r"(?<!^)(?=[A-Z])", "_", name).lower()
    code = _new.__code__.replace(co_filename=module.__file__, co_name=new_name, co_qualname=new_name) \
        if sys.version_info >= (3, 11) else _new.__code__.replace(co_filename=module.__file__, co_name=new_name)
    func = pytypes.FunctionType(code, {"make": make, "__name__": cls.__module__}, new_name)
    func.__module__, func.__qualname__ = cls.__module__, new_name
    new = njit(func)
    setattr(module, typeclass.__name__, typeclass)
    setattr(module, new_name, new)
    define(cls, typeclass, new)
    return make


def _new(*fields):  # the code of each bundle's constructor (`bundle`); `make` is that bundle's intrinsic
    return make(fields)  # noqa: F821
