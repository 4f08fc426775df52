"""Where a control period's wall time goes: per hop of the loop, from the bag alone.

Every message in a run's bag carries the wall time its writer published it (the DDS source
timestamp), and the loop's messages are stamped with the period they belong to. For each
period t_k the loop is

    plant: sensors(t_k) → estimator: estimate(t_k) → controllers: proposals(t_k)
      → supervisor: command(t_k) → plant: sensors(t_k+1)

so the hops are differences of publication times with the same stamp (the last one: the
next period's sensors after this command). Each hop holds the receiving node's wake-up,
decoding, its computation and its publishing, and the transport before it. The proposal →
command hop is the stabiliser's: read it on a run where the stabiliser is in charge (the
supervisor does not wait for a proposal its decision does not need).
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from interfaces.ros import contract as c
from interfaces.wire import WireError, decode_joint_state
from ros_ws.bag.reader import BagReader

HOPS = ("sensors → estimate", "estimate → proposal (swing-up)",
        "estimate → proposal (stabiliser)", "stabiliser proposal → command",
        "command → next sensors", "period (sensors → next sensors)")


def _published(bag_dir: Path) -> dict[str, dict[int, int]]:
    """topic name -> {stamp_ns: publication wall time ns} for the loop's topics."""
    topics = {c.absolute_name(t): t.name for t in
              (c.JOINT_STATES, c.ESTIMATE, c.COMMAND, *c.PROPOSALS.values())}
    out: dict[str, dict[int, int]] = {name: {} for name in topics.values()}
    for m in BagReader(bag_dir).messages():
        name = topics.get(m.topic)
        if name is None or not m.publish_time_ns:
            continue
        try:
            stamp = decode_joint_state(m.data).stamp_ns
        except WireError:
            continue
        out[name].setdefault(stamp, m.publish_time_ns)
    return out


def hop_times_ms(bag_dir: Path, stabilizer: str) -> dict[str, np.ndarray]:
    """Each hop's duration (ms) over the periods where the whole loop was recorded."""
    pub = _published(Path(bag_dir))
    sensors, estimate = pub[c.JOINT_STATES.name], pub[c.ESTIMATE.name]
    command = pub[c.COMMAND.name]
    swing = pub[c.PROPOSALS["swing_up"].name]
    stab = pub[c.PROPOSALS[stabilizer].name]
    stamps = sorted(sensors)
    period = np.median(np.diff(stamps)) if len(stamps) > 1 else 0
    hops: dict[str, list[float]] = {h: [] for h in HOPS}
    for stamp in stamps:
        nxt = stamp + period
        if not all(stamp in d for d in (estimate, command, swing, stab)) or nxt not in sensors:
            continue
        ms = 1e-6
        hops[HOPS[0]].append((estimate[stamp] - sensors[stamp]) * ms)
        hops[HOPS[1]].append((swing[stamp] - estimate[stamp]) * ms)
        hops[HOPS[2]].append((stab[stamp] - estimate[stamp]) * ms)
        hops[HOPS[3]].append((command[stamp] - stab[stamp]) * ms)
        hops[HOPS[4]].append((sensors[nxt] - command[stamp]) * ms)
        hops[HOPS[5]].append((sensors[nxt] - sensors[stamp]) * ms)
    return {h: np.array(v) for h, v in hops.items()}


def timeline_table(bag_dir: Path, stabilizer: str) -> str:
    """Markdown: p50 / p99 / max of each hop (ms)."""
    hops = hop_times_ms(bag_dir, stabilizer)
    n = len(hops[HOPS[-1]])
    if not n:
        return f"{bag_dir}: no period with the whole loop recorded"
    lines = [f"{n} periods of `{bag_dir}` (stabiliser {stabilizer}); wall ms from the "
             "publication times (DDS source timestamps) in the bag", "",
             "| hop | p50 | p99 | max |", "|---|---|---|---|"]
    for hop, v in hops.items():
        lines.append(f"| {hop} | {np.percentile(v, 50):.3f} | {np.percentile(v, 99):.3f} | "
                     f"{v.max():.3f} |")
    return "\n".join(lines)
