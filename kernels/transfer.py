"""Copies between a world's fields and numpy arrays, one kernel per kind of field.

Taichi's own `field.to_numpy()` and `field.from_numpy()` compile a kernel for every field
they meet, in each direction: about 55 ms each on a 2-core machine, and a world has some
sixty fields, so a new world cost seconds of compiling before its first step. Here the
fields of one element type (f32, i32, u32, u8 scalars; f32 or i32 vectors of one length)
share one copy kernel for each direction, which picks the field by its place in the
group at run time. A copy may take a leading block of a field (the first trials and robots of a
larger world) rather than all of it.
"""

import numpy as np

from .backend import MatrixField, ti

GROUP_SIZE = 32  # fields per kernel: Taichi warns when a static loop unrolls more
_NUMPY = {ti.f32: np.float32, ti.i32: np.int32, ti.u32: np.uint32, ti.u8: np.uint8}
MAX_DIMS = 4


@ti.data_oriented
class FieldCopier:
    """Reads and writes the fields of `fields` (name -> Taichi field, fixed from here on)."""

    def __init__(self, fields: dict):
        self._fields = dict(fields)
        by_kind: dict = {}
        for name, f in self._fields.items():
            if len(f.shape) > MAX_DIMS:
                raise ValueError(f"field {name!r} has {len(f.shape)} dimensions, over {MAX_DIMS}")
            by_kind.setdefault((f.dtype, _width(f)), []).append(name)
        self._groups: list[tuple] = []
        self._place: dict[str, tuple[int, int]] = {}  # name -> (group, index in group)
        for names in by_kind.values():
            for lo in range(0, len(names), GROUP_SIZE):
                chunk = names[lo : lo + GROUP_SIZE]
                for k, name in enumerate(chunk):
                    self._place[name] = (len(self._groups), k)
                self._groups.append(tuple(self._fields[n] for n in chunk))

    def dtype(self, name: str) -> type:
        """The numpy dtype of field `name`."""
        return _NUMPY[self._fields[name].dtype]

    def shape(self, name: str, lead: tuple = ()) -> tuple:
        """The shape of `read(name, lead)`."""
        f = self._fields[name]
        width = _width(f)
        return _block(name, f, lead) + ((width,) if width > 1 else ())

    def read(self, name: str, lead: tuple = ()) -> np.ndarray:
        """A new array of field `name`, or of its block ``[:lead[0], :lead[1], ...]`` (the
        dimensions after `lead` whole); vector fields add their components as a last axis."""
        block = _block(name, self._fields[name], lead)
        out = np.empty(self._flat_shape(name, block), self.dtype(name))
        group, k = self._place[name]
        self._copy(group, k, _dims(block), out, True)
        return out.reshape(self.shape(name, lead))

    def write(self, name: str, values, lead: tuple = ()) -> None:
        """Write `values` (the shape `read(name, lead)` gives) into field `name`; the
        rest of the field keeps its contents."""
        block = _block(name, self._fields[name], lead)
        shape = self.shape(name, lead)
        values = np.asarray(values, dtype=self.dtype(name))
        if values.shape != shape:
            raise ValueError(f"field {name!r}: values of shape {values.shape}, not {shape}")
        flat = np.ascontiguousarray(values).reshape(self._flat_shape(name, block))
        group, k = self._place[name]
        self._copy(group, k, _dims(block), flat, False)

    def _flat_shape(self, name: str, block: tuple) -> tuple:
        """The kernel's view of a block: one row per element, a column per component."""
        width = _width(self._fields[name])
        return (_count(block), width) if width > 1 else (_count(block),)

    @ti.kernel
    def _copy(self, group: ti.template(), k: ti.i32, dims: ti.types.vector(MAX_DIMS, ti.i32),
              flat: ti.types.ndarray(), to_numpy: ti.template()):  # fmt: skip
        """Copy field k of `group` to `flat` (to_numpy) or from it, in the block `dims`."""
        fields = ti.static(self._groups[group])
        for q in range(dims[0] * dims[1] * dims[2] * dims[3]):
            place = _unflatten(q, dims)
            for j in ti.static(range(len(fields))):
                if k == j:
                    f = ti.static(fields[j])
                    index = ti.Vector([place[a] for a in ti.static(range(len(f.shape)))])
                    if ti.static(isinstance(f, MatrixField)):
                        for c in ti.static(range(f.n)):
                            if ti.static(to_numpy):
                                flat[q, c] = f[index][c]
                            else:
                                f[index][c] = flat[q, c]
                    elif ti.static(to_numpy):
                        flat[q] = f[index]
                    else:
                        f[index] = flat[q]


@ti.func
def _unflatten(q, dims):
    """The index, in a block of `dims` (row-major), of flat place q; a field of fewer
    dimensions takes the leading components (its block pads `dims` with ones)."""
    index = ti.Vector([0] * MAX_DIMS, ti.i32)
    rest = q
    for a in ti.static(range(MAX_DIMS - 1, -1, -1)):
        index[a] = rest % dims[a]
        rest //= dims[a]
    return index


def _width(f) -> int:
    return f.n * f.m if isinstance(f, MatrixField) else 1


def _block(name: str, f, lead: tuple) -> tuple:
    lead = tuple(int(n) for n in lead)
    fits = len(lead) <= len(f.shape) and all(
        0 <= n <= s for n, s in zip(lead, f.shape[: len(lead)], strict=True)
    )
    if not fits:
        raise ValueError(f"field {name!r} of shape {f.shape} has no block {lead}")
    return lead + tuple(f.shape[len(lead) :])


def _dims(block: tuple) -> ti.types.vector:
    return ti.Vector(list(block) + [1] * (MAX_DIMS - len(block)), ti.i32)


def _count(block: tuple) -> int:
    n = 1
    for size in block:
        n *= size
    return n
