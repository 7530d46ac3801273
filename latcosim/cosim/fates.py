"""What became of every platoon member, and whether a platoon's verdict still stands.

A member's fate (``meta.json["members"]``):

- ``finished``: in the run to its planned end;
- ``removed``: taken out by the config (``[[removals]]``), a planned change of the chain:
  its follower re-links to its predecessor and the verdict is over the rest;
- ``lost``: SUMO no longer has it although nobody asked for that, with SUMO's reason
  (:data:`LOSS_REASONS`): the chain is broken, so the platoon gets no verdict (``null``
  with the reason) and the run is incomplete;
- ``running``: still driving when the run ended early (interrupted, time limit, stall).

Every fate records where it happened: ``t`` [s] and ``l`` [m] (arc length of the C.G.).
Pure functions: the SUMO facts come in as sets of vehicle ids.
"""

from __future__ import annotations

LOSS_REASONS = ("collision", "teleport", "route end", "unknown")
"""Why SUMO lost a member: removed after a collision (``--collision.action remove``),
teleported away (a jam or a lane end, with teleporting on), arrived at the end of its SUMO
route, or none SUMO reported."""

LOSS_EXPLANATIONS = {
    "collision": "SUMO removed it after a collision",
    "teleport": "SUMO teleported or removed it after it stood still",
    "route end": "it reached the end of its SUMO route",
    "unknown": "SUMO gave no reason",
}


def loss_reason(vehicle: str, collided: set[str], teleported: set[str],
                arrived: set[str], standing: set[str] = frozenset()) -> str:
    """SUMO's reason for losing ``vehicle``: the first of collision, teleport, route end
    that names it, else ``"unknown"``. SUMO lists a vehicle removed instead of teleported
    (``--time-to-teleport.remove``) as arrived: one that arrived while standing still
    (``standing``) cannot have driven to its route's end, so that is a teleport."""
    if vehicle in collided:
        return "collision"
    if vehicle in teleported or (vehicle in arrived and vehicle in standing):
        return "teleport"
    if vehicle in arrived:
        return "route end"
    return "unknown"


def departure(vehicle: str, t: float, l: float, removed: set[str], collided: set[str],
              teleported: set[str], arrived: set[str],
              standing: set[str] = frozenset()) -> dict:
    """The fate of a member that left the run at ``t`` [s], ``l`` [m]: ``removed`` if the
    config removed it, else ``lost`` with SUMO's reason (:func:`loss_reason`)."""
    if vehicle in removed:
        return {"fate": "removed", "reason": "removals in the config", "t": t, "l": l}
    reason = loss_reason(vehicle, collided, teleported, arrived, standing)
    return {"fate": "lost", "reason": reason, "t": t, "l": l,
            "detail": LOSS_EXPLANATIONS[reason]}


def roster(members: list[str], departed: dict[str, dict], present_at_end: dict[str, tuple],
           finished: bool) -> dict[str, dict]:
    """Every member's fate, in platoon order: those in ``departed`` keep theirs; the others
    (``present_at_end``: id -> ``(t, l)`` at the end) ``finished`` if their group reached
    its planned end, else ``running``."""
    out = {}
    for vid in members:
        if vid in departed:
            out[vid] = dict(departed[vid])
        else:
            t, l = present_at_end.get(vid, (float("nan"), float("nan")))
            out[vid] = {"fate": "finished" if finished else "running", "t": t, "l": l}
    return out


def lost(fates: dict[str, dict], members: list[str] | None = None) -> list[str]:
    """Members (of ``members``, default all) whose fate is ``lost``, in order."""
    names = fates if members is None else members
    return [v for v in names if fates.get(v, {}).get("fate") == "lost"]


def describe(vehicle: str, fate: dict) -> str:
    """One line: ``v5 lost (route end) at t = 107.56 s, l = 962.5 m``."""
    where = f"t = {fate['t']:.2f} s, l = {fate['l']:.1f} m"
    return f"{vehicle} {fate['fate']} ({fate.get('reason', '')}) at {where}"


def chain_verdict(verdict: dict | None, members: list[str],
                  fates: dict[str, dict]) -> tuple[dict | None, str]:
    """A platoon's verdict and why it has none: a chain broken by a lost member has no
    verdict (``None``, with the reason naming the losses); a planned removal keeps it."""
    broken = lost(fates, members)
    if broken:
        return None, "chain broken: " + "; ".join(describe(v, fates[v]) for v in broken)
    if verdict is None:
        return None, "no vehicle has data over the window"
    return verdict, ""


def overall_verdict(verdicts: list[dict | None]) -> dict | None:
    """The run's verdict over its platoons: ``None`` if any platoon has none, else each
    output string stable only if it is in every platoon."""
    if not verdicts or any(v is None for v in verdicts):
        return None
    return {key: all(v[key] for v in verdicts) for key in verdicts[0]}
