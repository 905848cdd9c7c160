"""What a claim of the paper is and how it is judged: the statuses, the unstated
parameters' ranges a claim is checked over, :class:`Claim`, :class:`Outcome`,
:func:`evaluate`, :func:`check_ranges`, the counts, the headline and the markdown table.
The claims themselves are data in :mod:`ehalab.paper.claims`."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from .measures import Runs

__all__ = ["STATUSES", "Range", "DAMPING", "LEAKAGE", "ETA_V", "SERVO", "R0", "DELTA2", "PILOT",
           "PLANT", "PREFILTER", "SINE", "STEP", "calibrated", "Claim", "Outcome", "Runner",
           "evaluate", "check_ranges", "counts", "headline", "claims_markdown"]

#: the four claim statuses, in the order the headline counts them
STATUSES = ("reproduced", "calibrated", "by-construction", "differs")


@dataclass(frozen=True)
class Range:
    """An unstated parameter a claim depends on, and the values it is checked at.

    Parameters
    ----------
    key : str
        Scenario key (``plant.cylinder.viscous_damping``, ``controller.afsmc.r0``).
    low, high : float
        For a ``reproduced`` claim: the ends of the plausible range [SI]. For a
        ``calibrated`` claim: the ends of the measured interval where the claim
        holds.
    plausible : tuple of float, optional
        ``calibrated`` only: the plausible range, wider than (low, high); the
        claim must fail at one of its ends (else it is reproduced and the data
        is out of date).
    """

    key: str
    low: float
    high: float
    plausible: tuple[float, float] | None = None


#: plant parameters the paper does not give, with their plausible ranges
#: (docs/paper-reproduction.md, "Unstated parameters"); the defaults sit inside
DAMPING = Range("plant.cylinder.viscous_damping", 500.0, 2000.0)
LEAKAGE = Range("plant.cylinder.leakage_resistance", 1e13, 1e15)
ETA_V = Range("plant.pump.volumetric_efficiency", 0.90, 0.98)
SERVO = Range("plant.servo.time_constant", 0.0, 0.005)
#: 0 = the fixed-pilot model (opens at plant.pocv.pilot_pressure), 5 = a high area ratio
PILOT = Range("plant.pocv.pilot_ratio", 0.0, 5.0)
PLANT = (DAMPING, LEAKAGE, ETA_V, SERVO, PILOT)
#: AFSMC choices the paper leaves open (docs/controllers.md, section 12)
R0 = Range("controller.afsmc.r0", 0.0, 0.18)
DELTA2 = Range("controller.afsmc.delta_2", 1e4, 2.5e5)
PREFILTER = Range("controller.afsmc.prefilter_tau", 0.2, 0.4)
SINE = PLANT + (R0, DELTA2)
STEP = SINE + (PREFILTER,)


def calibrated(ranges: tuple[Range, ...], **held: tuple[float, float]) -> tuple[Range, ...]:
    """`ranges` with the entries named in `held` (by the key's last part) narrowed to
    the measured interval where the claim holds; the plausible range is kept."""
    out = []
    for r in ranges:
        iv = held.pop(r.key.rsplit(".", 1)[1], None)
        out.append(r if iv is None else Range(r.key, iv[0], iv[1], (r.low, r.high)))
    if held:
        raise KeyError(f"no range for {sorted(held)}")
    return tuple(out)



@dataclass(frozen=True)
class Claim:
    """One quantitative claim of the paper's section 4.

    Parameters
    ----------
    id : str
        Stable identifier (used by tests and the docs).
    case : str
        Scenario name of the case (key of :data:`CASES`).
    figure : str
        The paper's figure(s) the claim refers to.
    quote : str
        The paper's words.
    paper : str
        The paper's value or statement, short.
    measure : callable
        ``measure(runs) -> dict`` with at least ``"value"``; other keys are
        named in `ours`.
    ours : str
        Format string over the measure's dict, for ehalab's value.
    criterion : str
        What must hold, in words (the paper's tolerance where it gives one).
    check : callable
        ``check(measured) -> bool`` implementing `criterion`.
    status : str
        One of :data:`STATUSES`: ``reproduced`` (holds at the ends of the
        plausible range of every unstated parameter in `ranges`),
        ``calibrated`` (holds only near a chosen value: `ranges` gives the
        measured interval), ``by-construction`` (true by the scenario's or
        controller's definition), ``differs`` (ehalab does not meet it).
    ranges : tuple of Range
        The unstated parameters the claim depends on (non-empty for
        ``reproduced`` and ``calibrated``).
    note : str
        How the text was read, and the reason where we differ.
    needs : tuple of str
        Further cases the measure reads (besides `case`).
    """

    id: str
    case: str
    figure: str
    quote: str
    paper: str
    measure: Callable[[Runs], dict]
    ours: str
    criterion: str
    check: Callable[[dict], bool]
    status: str = "reproduced"
    ranges: tuple[Range, ...] = PLANT
    note: str = ""
    needs: tuple[str, ...] = ()

    @property
    def cases(self) -> tuple[str, ...]:
        """Every case the measure reads."""
        return (self.case, *[c for c in self.needs if c != self.case])

    @property
    def expected_pass(self) -> bool:
        """Whether the criterion must hold at the defaults."""
        return self.status != "differs"


@dataclass(frozen=True)
class Outcome:
    """A claim evaluated over runs.

    Attributes
    ----------
    claim : Claim
        The claim.
    measured : dict
        What ehalab measured (``value`` and, for ranges, the per-key checks).
    passed : bool
        Whether the criterion holds.
    ranges : tuple of dict
        With :func:`check_ranges`: ``{key, low, high, holds, detail}`` per range entry.
    """

    claim: Claim
    measured: dict = field(default_factory=dict)
    passed: bool = False
    ranges: tuple[dict, ...] = ()

    @property
    def ours(self) -> str:
        """ehalab's value, formatted."""
        return self.claim.ours.format(**self.measured)

    @property
    def status(self) -> str:
        """The documented status (one of :data:`STATUSES`)."""
        return self.claim.status

    @property
    def problems(self) -> list[str]:
        """Why the measurement contradicts the documented status (empty: it agrees)."""
        c, out = self.claim, []
        if self.passed != c.expected_pass:
            out.append(f"criterion {'fails' if c.expected_pass else 'holds'} at the defaults")
        for r in self.ranges:
            if not r["holds"]:
                out.append(f"fails at a range end of {r['key']} ({r['detail']})")
        if c.status == "calibrated" and self.ranges:
            pl = [r for r in self.ranges if "holds_plausible" in r]
            if pl and all(r["holds_plausible"] for r in pl):
                out.append("holds across the whole plausible range: it is reproduced")
        return out

    @property
    def regression(self) -> bool:
        """True when the measurement contradicts the documented status."""
        return bool(self.problems)

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        c = self.claim
        d = {"id": c.id, "case": c.case, "figure": c.figure, "quote": c.quote,
             "paper": c.paper, "ours": self.ours, "criterion": c.criterion,
             "passed": self.passed, "status": c.status, "regression": self.regression,
             "problems": self.problems, "note": c.note,
             "measured": {k: v for k, v in self.measured.items()
                          if isinstance(v, (int, float))}}
        if c.status in ("reproduced", "calibrated"):
            d["range"] = [dict(r) for r in self.ranges]
        return d


def evaluate(claim: Claim, runs: Runs) -> Outcome:
    """Measure one claim over the runs.

    Parameters
    ----------
    claim : Claim
        The claim.
    runs : mapping
        ``{(scenario, controller): Result}``; must hold the runs the claim uses.

    Returns
    -------
    Outcome
        The measured values and whether the criterion holds.
    """
    measured = claim.measure(runs)
    return Outcome(claim, measured, bool(claim.check(measured)))


#: ``runner(case, overrides) -> {(case, controller): Result}``: the case's
#: compared controllers run with the overrides (see :func:`ehalab.paper.reproduce.range_runner`)
Runner = Callable[[str, Mapping[str, float]], Runs]


def _at(claim: Claim, runner: Runner, key: str, value: float) -> tuple[bool, str]:
    from ..sim.result import SimulationError

    try:
        runs: dict = {}
        for case in claim.cases:
            runs.update(runner(case, {key: value}))
        m = claim.measure(runs)
        return bool(claim.check(m)), claim.ours.format(**m)
    except (SimulationError, ValueError) as exc:
        return False, f"run failed: {exc}"


def check_ranges(outcome: Outcome, runner: Runner) -> Outcome:
    """Evaluate a claim at both ends of each of its ranges.

    Every range entry gets ``{key, low, high, holds, detail}`` (``holds``:
    the criterion holds at both ends); for a ``calibrated`` claim with a
    plausible range also ``plausible_low, plausible_high, holds_plausible``.
    ``by-construction`` and ``differs`` claims are returned unchanged.

    Parameters
    ----------
    outcome : Outcome
        The claim evaluated at the defaults (:func:`evaluate`).
    runner : callable
        ``runner(case, overrides) -> {(case, controller): Result}``
        (:func:`ehalab.paper.reproduce.range_runner`).

    Returns
    -------
    Outcome
        The same outcome with ``ranges`` filled in.
    """
    c = outcome.claim
    if c.status not in ("reproduced", "calibrated"):
        return outcome
    rows = []
    for r in c.ranges:
        lo, hi = _at(c, runner, r.key, r.low), _at(c, runner, r.key, r.high)
        row = {"key": r.key, "low": r.low, "high": r.high, "holds": lo[0] and hi[0],
               "detail": f"at {r.low:g}: {lo[1]}; at {r.high:g}: {hi[1]}"}
        if c.status == "calibrated" and r.plausible is not None:
            plo, phi = (_at(c, runner, r.key, v) for v in r.plausible)
            row.update({"plausible_low": r.plausible[0], "plausible_high": r.plausible[1],
                        "holds_plausible": plo[0] and phi[0],
                        "detail_plausible": f"at {r.plausible[0]:g}: {plo[1]}; "
                                            f"at {r.plausible[1]:g}: {phi[1]}"})
        rows.append(row)
    return Outcome(c, outcome.measured, outcome.passed, tuple(rows))


def counts(outcomes: list[Outcome]) -> dict[str, int]:
    """Number of claims per status, every status present (the headline).

    Parameters
    ----------
    outcomes : list of Outcome
        Evaluated claims.
    """
    return {s: sum(o.status == s for o in outcomes) for s in STATUSES}


def headline(outcomes: list[Outcome]) -> str:
    """One sentence counting each status (and the regressions, if any).

    Parameters
    ----------
    outcomes : list of Outcome
        Evaluated claims.
    """
    n = counts(outcomes)
    text = (f"{len(outcomes)} claims: {n['reproduced']} reproduced, {n['calibrated']} "
            f"calibrated, {n['by-construction']} by construction, {n['differs']} differ")
    bad = sum(o.regression for o in outcomes)
    return text + (f"; {bad} contradicted by this run (regressions)." if bad else ".")


def _md_escape(s: str) -> str:
    return s.replace("|", "\\|")


def _range_md(o: Outcome) -> str:
    if not o.ranges:
        return "–"
    parts = []
    for r in o.ranges:
        mark = "holds" if r["holds"] else "**fails**"
        txt = f"`{r['key'].split('.', 1)[1]}` {r['low']:g}…{r['high']:g} {mark}"
        if "holds_plausible" in r:
            txt += (f" (plausible {r['plausible_low']:g}…{r['plausible_high']:g}: "
                    f"{'holds' if r['holds_plausible'] else 'fails'})")
        parts.append(txt)
    return "; ".join(parts)


def claims_markdown(outcomes: list[Outcome], notes: bool = True) -> str:
    """The paper-vs-ehalab table in Markdown.

    Parameters
    ----------
    outcomes : list of Outcome
        Evaluated claims.
    notes : bool
        Add each claim's note under the table.
    """
    head = "| id | fig. | the paper | ehalab | criterion | status | range checked |"
    rows = [head, "|---|---|---|---|---|---|---|"]
    for o in outcomes:
        c = o.claim
        res = f"**{o.status}**" + (" — **contradicted**" if o.regression else "")
        rows.append(f"| `{c.id}` | {c.figure} | \"{_md_escape(c.quote)}\" ({c.paper}) | "
                    f"{_md_escape(o.ours)} | {_md_escape(c.criterion)} | {res} | "
                    f"{_md_escape(_range_md(o))} |")
    text = "\n".join(rows) + "\n"
    if notes:
        lines = [f"* `{o.claim.id}` ({o.status}): {o.claim.note}" for o in outcomes
                 if o.claim.note]
        if lines:
            text += "\nNotes:\n\n" + "\n".join(lines) + "\n"
    return text
