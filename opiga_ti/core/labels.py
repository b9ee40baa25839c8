"""Algorithms' titles and colours in figures and the report, by name.

`register_controller` adds every controller it registers; `opiga_ti.results.load_run`
adds the ones a run folder's manifests recorded, so figures of a run are drawn with its
algorithms' titles and colours without importing the controllers (nor Taichi, nor the
plugins the sweep ran with).
"""

from __future__ import annotations

DEFAULT_COLOUR = "#7f7f7f"  # an algorithm nobody labelled is drawn grey, under its name

_LABELS: dict[str, tuple[str, str]] = {}  # name -> (title, colour), in order of first adding


def add(name: str, title: str, colour: str) -> None:
    """Label algorithm `name`; a name added again keeps its place in `names()`."""
    _LABELS[name] = (str(title), str(colour))


def names() -> tuple[str, ...]:
    """Every labelled algorithm, in the order first added (the paper's five first)."""
    return tuple(_LABELS)


def title(name: str) -> str:
    """The algorithm's name in figures and the report (the name itself if unlabelled)."""
    return _LABELS.get(name, (name, DEFAULT_COLOUR))[0]


def colour(name: str) -> str:
    """The algorithm's matplotlib colour (`DEFAULT_COLOUR` if unlabelled)."""
    return _LABELS.get(name, (name, DEFAULT_COLOUR))[1]


def table(algorithms=None) -> dict[str, list[str]]:
    """``{name: [title, colour]}`` of `algorithms` (default: every labelled one), as a
    run's manifest records them."""
    return {n: [title(n), colour(n)] for n in (names() if algorithms is None else algorithms)}


def add_table(recorded: dict) -> None:
    """Add the labels of a manifest's ``algorithms`` table (see `table`); malformed
    entries are ignored (the algorithm is then drawn under its name)."""
    for name, pair in (recorded or {}).items():
        if isinstance(pair, (list, tuple)) and len(pair) == 2 and name not in _LABELS:
            add(name, *pair)
