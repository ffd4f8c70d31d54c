"""The learning layer's settings: the evaluation, the features and each detector's, as the app's config nodes.

:class:`EvalConfig` (``eval``), :class:`FeaturesConfig` (``features``, with the forward selection
of ``features=sfs``), :class:`SVMConfig`, :class:`WardConfig`, :class:`ThresholdConfig`, :class:`CNNConfig` (the
detectors' groups) and :class:`MulticlassConfig` (``multiclass``) are the Hydra structured
configs of :class:`falldet.experiments.app.config.RunConfig`, defined here with what they configure.

:class:`EvalConfig` is used directly as ``RunConfig.eval`` (the Hydra structured config),
so its defaults are the app's: the coarse-to-fine search, fitting on every second
training window and two folds in parallel (the settings of docs/results.md). Python
callers get the same defaults.

The feature list and the window length are not in it: they are :class:`FeaturesConfig`,
which the relevance table and the Ward detector's ``n_window`` also read, and they
describe the windows rather than the evaluation. So
:func:`~falldet.learn.evaluation.prepare_windows` takes them as arguments and
:func:`~falldet.learn.evaluation.evaluate_detector` evaluates the windows it is given,
recording their feature names and window length in its results: the two cannot disagree.

Kept light (standard library only): the CLI imports it at start-up with the structured
config, long before anything needs scikit-learn (the default feature list is read from
:mod:`falldet.learn.features` only when a :class:`FeaturesConfig` is built). Written for OmegaConf 2.3: a choice is
a str Enum (OmegaConf rejects any other value when the config is composed, listing the
allowed ones; it has no ``Literal``), ``float | None`` is an optional float. The range
checks are each config's ``check()`` (:class:`falldet.checks.Checked`), which runs when ``OmegaConf.to_object``
instantiates the config and whenever Python code builds one.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from enum import Enum, StrEnum
from typing import Any

from falldet.checks import Checked
from falldet.errors import ConfigError


class SearchStrategy(StrEnum):
    """``eval.search``: how the training-lead-time grid is searched (see "
                                                                     ":mod:`falldet.learn.model_selection.tlt_search`)."""

    top_down = "top_down"  # from the top, stop at the first feasible TLT (exact)
    grid = "grid"  # every TLT (exact, and the whole FPR/FNR curve)
    coarse_to_fine = "coarse_to_fine"  # every coarse_factor-th TLT, then bisection (exact on an interval)


@dataclass
class EvalConfig(Checked):
    """Folds, FPR/FNR bounds, the training-lead-time search and the sample selection (Sections II.D, III.C)."""

    n_monitor: int = 1  # consecutive faulty windows that make a declaration
    n_folds: int = 5
    #: Fraction of the non-test trajectories used for validation (0.25 of 80 % = 20 %: a 60/20/20 split).
    val_fraction: float = 0.25
    seed: int = 0
    max_fpr: float = 0.0
    max_fnr: float = 0.0
    #: Fixed training lead time (s); None searches [0, tlt_max] on a grid of tlt_step.
    training_lead_time: float | None = None
    tlt_max: float = 2.0
    tlt_step: float = 0.03  # s, the sample period
    search: SearchStrategy = SearchStrategy.coarse_to_fine
    coarse_factor: int = 5  # coarse_to_fine: grid points per coarse step
    t_transient: float = 2.0  # s dropped at the start of every trajectory
    safe_duration: float | None = 6.0  # s kept of a safe trajectory after the transient (None: all)
    incipient_from_onset: bool = True  # incipient trajectories keep only the data from the onset on
    #: Fit on every train_stride-th window of each training trajectory (1: all, the paper's method; scoring
    #: (validation, test) always uses every window). 2 halves the fits' cost with the same rates (docs/results.md).
    train_stride: int = 2
    #: Also fit the time-to-fall regressor (``ttf.*``) per fold and score it at each detector's declarations
    #: (falldet/learn/metrics/ttf.py; docs/results.md "Time to fall"). Off: the outputs are as before.
    ttf: bool = False

    def check(self) -> None:
        try:
            self.search = SearchStrategy(self.search)
        except ValueError:
            raise ConfigError(
                f"eval.search must be one of {[s.value for s in SearchStrategy]}, got {self.search!r}"
            ) from None
        bounds = {
            "n_monitor": (self.n_monitor >= 1, ">= 1"),
            "n_folds": (self.n_folds >= 2, ">= 2"),
            "val_fraction": (0 < self.val_fraction < 1, "in (0, 1)"),
            "max_fpr": (0 <= self.max_fpr <= 1, "a rate in [0, 1]"),
            "max_fnr": (0 <= self.max_fnr <= 1, "a rate in [0, 1]"),
            "tlt_step": (self.tlt_step > 0, "> 0"),
            "tlt_max": (self.tlt_max >= 0, ">= 0"),
            "coarse_factor": (self.coarse_factor >= 1, ">= 1"),
            "train_stride": (self.train_stride >= 1, ">= 1"),
        }
        for name, (ok, rule) in bounds.items():
            if not ok:
                raise ConfigError(f"eval.{name} must be {rule}, got {getattr(self, name)}")
        tlt = self.training_lead_time
        if tlt is not None and not 0 <= tlt <= self.tlt_max:
            raise ConfigError(f"eval.training_lead_time must be in [0, eval.tlt_max={self.tlt_max}], got {tlt}")

    def to_dict(self) -> dict[str, Any]:
        """Plain values (choices as their strings), for results.json."""
        return {k: v.value if isinstance(v, Enum) else v for k, v in asdict(self).items()}


class FeatureSelection(StrEnum):
    """``features.selection`` (group ``features=default|sfs``): the multi-class detectors' features."""

    none = "none"  # features.names (or multiclass.*_features)
    #: sequential forward selection per fold and detector (falldet/learn/model_selection/feature_selection.py)
    sfs = "sfs"


@dataclass
class SFSConfig:
    """``features=sfs``: forward selection with a Ward surrogate at a fixed TLT, on a subsample (docs/results.md)."""

    n_abrupt: int = 6  # the paper's Table III: 6 abrupt-fault features
    n_incipient: int = 4  # and 4 incipient-fault features
    candidates: list[str] | None = None  # None: every feature compute_features produces
    training_lead_time: float = 1.5  # s, the surrogate's labels (near the TLTs the binary search picks)
    n_splits: int = 3  # GroupKFold folds (by trajectory)
    max_trajectories: int | None = 120  # per fold and fault type (seeded, stratified); None: all
    cache_dir: str = "outputs/feature_selection"  # chosen sets saved here and reused


def paper_features() -> list[str]:
    """The seven features of eq. (4) (:data:`falldet.learn.features.FEATURES_MAIN`), the default ``features.names``."""
    from falldet.learn.features import FEATURES_MAIN  # when a config is built: features.py imports Pinocchio

    return list(FEATURES_MAIN)


@dataclass
class FeaturesConfig:
    """The ``features`` group: the window length, the features of every detector, and how the multi-class
    detectors' features are chosen."""

    n_window: int = 10
    names: list[str] = field(default_factory=paper_features)
    selection: FeatureSelection = FeatureSelection.none
    sfs: SFSConfig = field(default_factory=SFSConfig)
    #: Divide every feature by its robot's scale of its unit (falldet/learn/scaling.py: lengths over the standing
    #: CoM height, velocities over sqrt(g l), ...), so that robots of other sizes share units (+experiment=transfer).
    dimensionless: bool = False


@dataclass
class SVMConfig:
    """The ``svm`` group: :class:`~falldet.learn.detectors.SVMDetector`'s soft margin and RBF width."""

    C: float = 10.0
    #: "scale", "auto" or a positive number (Any: OmegaConf's float | str would refuse an int such as 1);
    #: SVMDetector's parameter constraints check it.
    gamma: Any = "scale"


@dataclass
class WardConfig:
    """The ``ward`` group: :class:`~falldet.learn.detectors.WardEffortDetector`'s R regularisation and subsample."""

    ridge: float = 1e-6
    #: absolute | relative: R's eigenvalue floor is ridge, or ridge times its largest eigenvalue (docs/results.md)
    floor: str = "absolute"
    max_dcor_samples: int = 3000


@dataclass
class ThresholdConfig:
    """The one-feature baseline (``falldet.learn.detectors.ThresholdDetector``)."""

    span: int = 3  # samples over which the feature's change is taken (0.09 s at the 0.03 s period)


@dataclass
class CapturePointConfig:
    """The capture-point rule (``falldet.learn.detectors.CapturePointDetector``, docs/baselines.md)."""

    margin: float | None = None  # foot lengths past the support's edge (>= 0); null: tuned under the bounds


@dataclass
class EdgeTimeConfig:
    """The time-to-the-edge rule (``falldet.learn.detectors.EdgeTimeDetector``, docs/baselines.md)."""

    bound: float | None = None  # s (>= 0); null: tuned under the bounds


@dataclass
class CopEdgeConfig:
    """The centre-of-pressure-at-the-edge rule (``falldet.learn.detectors.CopEdgeDetector``, docs/baselines.md)."""

    distance: float | None = None  # foot lengths from the toe or heel (>= 0); null: tuned under the bounds
    dwell: int = 3  # consecutive samples at the edge (>= 1, at most features.n_window; 0.09 s at 0.03 s)


@dataclass
class TTFConfig(Checked):
    """The ``ttf`` group: :class:`~falldet.learn.ttf.TimeToFallRegressor`'s settings (used with ``eval.ttf=true``)."""

    #: s: targets clipped there (the fall taken as not yet decided further out; docs/results.md "Time to fall")
    horizon: float = 2.5
    max_iter: int = 300
    learning_rate: float = 0.1
    max_depth: int = 8
    max_leaf_nodes: int = 31
    bin_width: float = 0.1  # s of remaining time per row of the rest-of-the-fall table
    #: With detectors=[..., cnn]: also the CNN time-to-fall head (the cnn.* network, squared loss) on the CNN's
    #: raw-signal windows, scored at the same declarations beside the trees (results.json ttf_cnn_head)
    cnn_head: bool = True

    def check(self) -> None:
        bounds = {"horizon": self.horizon > 0, "max_iter": self.max_iter >= 1, "learning_rate": self.learning_rate > 0,
                  "max_depth": self.max_depth >= 1, "max_leaf_nodes": self.max_leaf_nodes >= 2,
                  "bin_width": self.bin_width > 0}
        for name, ok in bounds.items():
            if not ok:
                raise ConfigError(f"ttf.{name} out of range: {getattr(self, name)}")


@dataclass
class CNNConfig:
    """The ``cnn`` group: :class:`~falldet.learn.detectors.cnn.CNNDetector`'s network and training (docs/cnn.md)."""

    n_conv: int = 2  # conv1d + ReLU layers
    n_filters: int = 16  # filters per conv layer
    kernel_size: int = 3  # samples per kernel
    hidden: int = 16  # units of the dense layer after the global average pooling
    n_epochs: int = 20
    batch_size: int = 512
    learning_rate: float = 3e-3  # Adam's step
    alpha: float = 1e-4  # L2 penalty on the weights
    class_weight: str | None = None  # None or "balanced"
    #: what trains it: "numpy" (the hand-written backward pass; the planar robots' measured figures) or "jax" (JAX's
    #: autodiff and optax's Adam, the nn extra: 2.9x faster on the whole G1's 80 measured channels, docs/cnn.md)
    backend: str = "numpy"


@dataclass
class MulticlassConfig:
    """``+experiment=multiclass``: the fault-type identifier and the features of each model (Section IV)."""

    #: rates that an abrupt push changes within a few samples
    identifier_features: list[str] = field(default_factory=lambda: ["v_com_x", "L_com", "v_torso_angle"])
    identifier_C: float = 1.0
    abrupt_features: list[str] | None = None  # None: features.names
    incipient_features: list[str] | None = None  # None: features.names


__all__ = [
    "CNNConfig",
    "CapturePointConfig",
    "CopEdgeConfig",
    "EdgeTimeConfig",
    "EvalConfig",
    "FeatureSelection",
    "FeaturesConfig",
    "MulticlassConfig",
    "SFSConfig",
    "SVMConfig",
    "SearchStrategy",
    "TTFConfig",
    "ThresholdConfig",
    "WardConfig",
    "paper_features",
]
