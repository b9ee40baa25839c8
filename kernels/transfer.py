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

from .backend import MatrixField, current_arch, ti

GROUP_SIZE = 32  # fields per kernel: Taichi warns when a static loop unrolls more
_NUMPY = {ti.f32: np.float32, ti.i32: np.int32, ti.u32: np.uint32, ti.u8: np.uint8}
MAX_DIMS = 4


class FieldCopier:
    """Reads and writes the fields of `fields` (name -> Taichi field, fixed from here on).

    Each field's shape, width, dtype and place in its group are looked up once, here: a
    Taichi field's `shape` and an attribute of a `ti.data_oriented` object cost
    microseconds each, and a run copies hundreds of times (`_CopyKernels` holds the
    kernel apart, so this class's attributes are plain ones).
    """

    def __init__(self, fields: dict):
        by_kind: dict = {}
        for name, f in fields.items():
            if len(f.shape) > MAX_DIMS:
                raise ValueError(f"field {name!r} has {len(f.shape)} dimensions, over {MAX_DIMS}")
            by_kind.setdefault((f.dtype, _width(f)), []).append(name)
        groups: list[tuple] = []
        # name -> (shape, width, numpy dtype, group, index in group)
        self._info: dict[str, tuple] = {}
        for names in by_kind.values():
            for lo in range(0, len(names), GROUP_SIZE):
                chunk = names[lo : lo + GROUP_SIZE]
                for k, name in enumerate(chunk):
                    f = fields[name]
                    self._info[name] = (tuple(f.shape), _width(f), _NUMPY[f.dtype], len(groups), k)
                groups.append(tuple(fields[n] for n in chunk))
        self._kernels = _CopyKernels(tuple(groups))

    def dtype(self, name: str) -> type:
        """The numpy dtype of field `name`."""
        return self._info[name][2]

    def shape(self, name: str, lead: tuple = ()) -> tuple:
        """The shape of `read(name, lead)`."""
        shape, width = self._info[name][:2]
        return _with_width(_block(name, shape, lead), width)

    def read(self, name: str, lead: tuple = ()) -> np.ndarray:
        """A new array of field `name`, or of its block ``[:lead[0], :lead[1], ...]`` (the
        dimensions after `lead` whole); vector fields add their components as a last axis."""
        shape, width, dtype, group, k = self._info[name]
        block = _block(name, shape, lead)
        out = np.empty(_flat_shape(block, width), dtype)
        self._kernels.copy(group, k, *_dims(block), out, True)
        return out.reshape(_with_width(block, width))

    def write(self, name: str, values, lead: tuple = ()) -> None:
        """Write `values` (the shape `read(name, lead)` gives) into field `name`; the
        rest of the field keeps its contents."""
        shape, width, dtype, group, k = self._info[name]
        block = _block(name, shape, lead)
        want = _with_width(block, width)
        values = np.asarray(values, dtype=dtype)
        if values.shape != want:
            raise ValueError(f"field {name!r}: values of shape {values.shape}, not {want}")
        flat = np.ascontiguousarray(values).reshape(_flat_shape(block, width))
        self._kernels.copy(group, k, *_dims(block), flat, False)


@ti.data_oriented
class _CopyKernels:
    """The copy kernel of `FieldCopier`, one compile per group of fields and direction.

    On the CPU the copy loop runs in the calling thread: handing a loop to Taichi's
    thread pool costs about 60 us a launch, more than copying a run's fields takes (a
    field of 10^6 robots: a few milliseconds either way). On a GPU it stays parallel."""

    def __init__(self, groups: tuple):
        self.groups = groups
        self.serial = current_arch() == "cpu"

    @ti.kernel
    def copy(self, group: ti.template(), k: ti.i32, d0: ti.i32, d1: ti.i32, d2: ti.i32,
             d3: ti.i32, flat: ti.types.ndarray(), to_numpy: ti.template()):  # fmt: skip
        """Copy field k of `group` to `flat` (to_numpy) or from it, in the block
        d0 x d1 x d2 x d3 (trailing ones where the field has fewer dimensions)."""
        fields = ti.static(self.groups[group])
        dims = ti.Vector([d0, d1, d2, d3], ti.i32)
        ti.loop_config(serialize=self.serial)
        for q in range(d0 * d1 * d2 * d3):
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


def _block(name: str, shape: tuple, lead: tuple) -> tuple:
    """The block of a field of `shape` that `lead` names: lead, then the rest whole."""
    lead = tuple(int(n) for n in lead)
    fits = len(lead) <= len(shape) and all(
        0 <= n <= s for n, s in zip(lead, shape[: len(lead)], strict=True)
    )
    if not fits:
        raise ValueError(f"field {name!r} of shape {shape} has no block {lead}")
    return lead + shape[len(lead) :]


def _with_width(block: tuple, width: int) -> tuple:
    """The numpy shape of a block of a field: vector fields add their components as a
    last axis."""
    return block + ((width,) if width > 1 else ())


def _dims(block: tuple) -> tuple:
    """The block's sizes padded with ones to MAX_DIMS: the copy kernel's d0 .. d3."""
    return block + (1,) * (MAX_DIMS - len(block))


def _flat_shape(block: tuple, width: int) -> tuple:
    """The kernel's view of a block: one row per element, a column per component."""
    n = 1
    for size in block:
        n *= size
    return (n, width) if width > 1 else (n,)
