"""Feeding a FallDetector block by hand: one trajectory's rows at their instants, as the simulator would."""

from __future__ import annotations

import pandas as pd

from falldet.schema import CONTACT_FORCE_COLUMNS, MEASURED_COLUMNS, Q_NAMES, V_NAMES
from falldet.sim.blocks.detector import DetectorRecord, FallDetector


def feed_rows(block: FallDetector, rows: pd.DataFrame) -> DetectorRecord:
    """Run ``block``'s periodic event on each row (the measurements, or the true state, forces and mode, as
    the block reads them); the block's record."""
    ctx = block.create_context()
    (event,) = block.periodic_events
    for row in rows.itertuples(index=False):
        ctx.time = row.t
        if block.measured:
            ctx.fix_input("measurements", [getattr(row, c) for c in MEASURED_COLUMNS])
        else:
            ctx.fix_input("state", [getattr(row, c) for c in (*Q_NAMES, *V_NAMES)])
            ctx.fix_input("contact_forces", [getattr(row, c) for c in CONTACT_FORCE_COLUMNS])
            ctx.fix_input("contact_mode", row.contact_mode)
        event.callback(ctx)
    return ctx.discrete
