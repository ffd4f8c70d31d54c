"""Is the horizon long enough? Safe-labelled trajectories that end mid-fall.

A trajectory counts as a fall only if the fall monitor fires before ``dataset.t_final``. A robot whose falls are
slow (Romeo's take up to 4.5 s after the push) can still be toppling at the horizon and is then labelled safe:
a false label that a detector's FPR = 0 bound pays for with its whole lead. Standing, the foot's pitch is at most
about 0.01 rad (the compliant ground's settled tilt); a safe trajectory whose foot is pitched more than
:data:`UNSETTLED_PITCH` at its last sample has not settled by the horizon.
"""

from __future__ import annotations

import pandas as pd

#: |foot pitch| (rad) at the last sample above which a safe trajectory has not settled (5x the settled tilt)
UNSETTLED_PITCH = 0.05


def unsettled_at_horizon(trajectories: pd.DataFrame, samples: pd.DataFrame,
                         pitch: float = UNSETTLED_PITCH) -> pd.DataFrame:
    """The safe trajectories whose foot is pitched more than ``pitch`` at their last sample: id, t, foot_angle."""
    safe = trajectories.loc[~trajectories["fell"].astype(bool), "trajectory_id"]
    last = samples[samples["trajectory_id"].isin(safe)].groupby("trajectory_id", sort=True).tail(1)
    return last.loc[last["foot_angle"].abs() > pitch, ["trajectory_id", "t", "foot_angle"]].reset_index(drop=True)


def horizon_warning(unsettled: pd.DataFrame, t_final: float) -> str | None:
    """One line naming them and what to do, or None when every safe trajectory has settled."""
    if unsettled.empty:
        return None
    shown = ", ".join(f"{int(r.trajectory_id)} ({r.foot_angle:+.2f} rad at {r.t:.2f} s)"
                      for r in unsettled.head(5).itertuples())
    more = f" and {len(unsettled) - 5} more" if len(unsettled) > 5 else ""
    return (f"{len(unsettled)} safe-labelled trajectories end mid-fall, foot pitched more than {UNSETTLED_PITCH} rad "
            f"at the horizon dataset.t_final={t_final} s: {shown}{more}; they may be falls the horizon cut short "
            f"(raise dataset.t_final)")
