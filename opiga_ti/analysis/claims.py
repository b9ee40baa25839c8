"""Which of the paper's claims each experiment tests, by experiment name.

A claim is ``(claim, check)``: ``check(tables, metric)`` returns a
`opiga_ti.analysis.paper.ClaimResult` (or a (verdict, evidence) pair) or raises
`opiga_ti.analysis.paper.MissingData`. The built-in experiments' claims are
registered here; an experiment from outside the package registers its own with
`register_claims`. The agreement table of a run (`paper.agreement`) takes `all_claims()`.
"""

from __future__ import annotations

from ..core.errors import ConfigError
from ..world import environments
from . import paper

CLAIMS: dict[str, tuple] = {}  # experiment name -> ((claim, check), ...), in order


def register_claims(experiment: str, claims) -> None:
    """Record the claims `experiment` tests; ConfigError if it already has others."""
    claims = tuple(claims)
    if CLAIMS.get(experiment, claims) != claims:
        raise ConfigError(f"experiment {experiment!r} already has its claims")
    CLAIMS[experiment] = claims


def all_claims() -> list:
    """Every experiment's claims, in the order their experiments were registered."""
    return [claim for claims in CLAIMS.values() for claim in claims]


def _learning_claims() -> tuple:
    """One per paper environment: its default learning time has the best mean."""
    out = []
    for name in environments.PAPER:
        env = environments.get(name)
        claim = f"{env.title} learning time: {env.learning_time_s:g} s has the best mean"
        out.append((claim, paper.learning_claim(name)))
    return tuple(out)


for _name, _claims in (
    ("learning-time", _learning_claims()),
    ("comparison", paper.COMPARISON_CLAIMS),
    ("generalization", paper.GENERALIZATION_CLAIMS),
    ("behaviour", paper.BEHAVIOUR_CLAIMS),
    ("encounters", paper.ENCOUNTER_CLAIMS),
):
    register_claims(_name, _claims)
