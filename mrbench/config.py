"""The configuration schema and the checks a grid point must pass before any work starts.

Hydra composes `conf/`; the dataclasses here give every scalar a type (so `labeled_pct=abc`
fails in Hydra), and `validate` turns impossible values into one clear error naming the fix.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING, DictConfig, OmegaConf

# Table 5's two window schedules (PROTOCOL.md): force/temperature seconds with 0.2 s of
# microphone, and microphone seconds with 4 s of force/temperature.
TABLE5_FT_SECONDS = (4.0, 3.0, 2.0, 1.0, 0.5, 0.2, 0.1)
TABLE5_MIC_SECONDS = (1.0, 0.7, 0.5, 0.3, 0.2, 0.1, 0.05)
RECORDED_FT_SECONDS = 4.0   # the rig records 4 s after contact (PROTOCOL.md); windows cannot exceed it
RECORDED_MIC_SECONDS = 1.0


class ConfigError(ValueError):
    """A configuration value that cannot work; the message says which and how to fix it."""


@dataclass
class DataConfig:
    source: str = "simulated"
    root: Optional[str] = None
    objects_per_material: Optional[int] = 12  # null: accept the count the files hold
    touches_per_object: Optional[int] = 100  # null: accept any count (real files)
    seed: int = 0


@dataclass
class ModalityConfig:
    name: str = "force_temperature"


@dataclass
class ProtocolConfig:
    name: str = "kfold6"
    max_folds: Optional[int] = None


@dataclass
class ProfileConfig:
    name: str = "paper"
    max_folds: dict = field(default_factory=lambda: {"kfold6": None, "loo": None})
    # per model (the `model=` choice), the top-level parameters this profile sets
    model_params: dict = field(default_factory=dict)
    # table 6 on tiny data: a pool larger than the training fold becomes the whole fold
    # (recorded as a param; the report notes the capped cells) instead of a refused point
    cap_unlabeled_pool: bool = False


@dataclass
class MRBenchConfig:
    data: DataConfig = field(default_factory=DataConfig)
    modality: ModalityConfig = field(default_factory=ModalityConfig)
    model: Any = MISSING
    protocol: ProtocolConfig = field(default_factory=ProtocolConfig)
    profile: ProfileConfig = field(default_factory=ProfileConfig)
    seed: int = 0
    labeled_pct: float = 100.0
    unlabeled_per_class: Optional[int] = None
    ft_seconds: float = 4.0
    mic_seconds: float = 0.2
    window_step: Optional[int] = None
    table: Optional[int] = None
    force: bool = False
    device: str = "auto"
    batch_folds: str = "auto"
    threads: Optional[int] = None
    fold_jobs: Optional[str] = "auto"
    stale_hours: float = 12.0
    experiment_name: str = "mrbench"
    cache_dir: str = ".cache/mrbench"


def _table5_window(modality: str, step: int, which: str) -> float:
    """Resolve table 5's window for one (modality, step): the microphone set varies the
    microphone window, every other set varies the force/temperature window."""
    step = int(step)
    mic_only = modality == "contact_mic"
    if which == "ft":
        return RECORDED_FT_SECONDS if mic_only else TABLE5_FT_SECONDS[step]
    return TABLE5_MIC_SECONDS[step] if mic_only else 0.2


def _paper_epoch_iterations(objects_per_material, touches_per_object, batch_size) -> int:
    """Table 6's epoch: floor(training fold / batch) iterations, the training fold being 5/6 of
    all touches under stratified 6-fold, however small the pool the model is handed."""
    if objects_per_material is None or touches_per_object is None:
        raise ConfigError("table 6 sizes the paper's epoch from the data's size: set data.objects_per_material "
                          "and data.touches_per_object (12 and 100 for MREO)")
    n_touches = 6 * int(objects_per_material) * int(touches_per_object)
    return max(1, (n_touches * 5 // 6) // int(batch_size))


def register() -> None:
    """Register the schema and resolvers once per process (Hydra needs them before composing)."""
    cs = ConfigStore.instance()
    cs.store(name="mrbench_schema", node=MRBenchConfig)
    if not OmegaConf.has_resolver("table5_window"):
        OmegaConf.register_new_resolver("table5_window", _table5_window)
    if not OmegaConf.has_resolver("paper_epoch_iterations"):
        OmegaConf.register_new_resolver("paper_epoch_iterations", _paper_epoch_iterations)


def validate(cfg: DictConfig) -> None:
    """Reject values that cannot produce a result, before any data is loaded or model trained."""
    from mrbench.features import MODALITIES

    p = cfg.labeled_pct
    if not (0 < p <= 100):
        raise ConfigError(f"labeled_pct={p} is out of range: it is a percentage in (0, 100], e.g. labeled_pct=4")
    if cfg.unlabeled_per_class is not None and cfg.unlabeled_per_class < 0:
        raise ConfigError(f"unlabeled_per_class={cfg.unlabeled_per_class} must be >= 0 (table 6 uses 0..960)")
    if not (0 < cfg.ft_seconds <= RECORDED_FT_SECONDS):
        raise ConfigError(
            f"ft_seconds={cfg.ft_seconds} is outside the recordings: force/temperature windows run "
            f"from 0.1 s before contact to at most {RECORDED_FT_SECONDS} s after (0 < ft_seconds <= 4)"
        )
    if not (0 < cfg.mic_seconds <= RECORDED_MIC_SECONDS):
        raise ConfigError(
            f"mic_seconds={cfg.mic_seconds} is outside the recordings: microphone windows are centred on "
            f"contact and at most {RECORDED_MIC_SECONDS} s long (0 < mic_seconds <= 1)"
        )
    if cfg.modality.name not in MODALITIES:
        raise ConfigError(f"unknown modality set {cfg.modality.name!r}; choose one of {', '.join(MODALITIES)}")
    from mrbench.protocols import PROTOCOLS  # imports scikit-learn: after the checks that need nothing

    if cfg.protocol.name not in PROTOCOLS:
        raise ConfigError(f"unknown protocol {cfg.protocol.name!r}; choose one of {', '.join(PROTOCOLS)}")
    if cfg.data.source not in ("simulated", "mreo"):
        raise ConfigError(f"unknown data source {cfg.data.source!r}; use data=sim or data=mreo data.root=DIR")
    if cfg.data.source == "mreo" and not cfg.data.root:
        raise ConfigError("data=mreo needs the folder of the processed pickles: data.root=/path/to/processed")
    if any(v is not None and v < 1 for v in (cfg.data.objects_per_material, cfg.data.touches_per_object)):
        raise ConfigError("data.objects_per_material and data.touches_per_object must be >= 1 "
                          "(or null, for data=mreo, to accept the files' own counts)")
    if str(cfg.batch_folds) not in ("auto", "true", "false", "True", "False"):
        raise ConfigError(f"batch_folds={cfg.batch_folds} must be auto, true or false")
    if not isinstance(cfg.model, (dict, DictConfig)) or "_target_" not in cfg.model:
        raise ConfigError("the model config needs a `_target_` naming an estimator class, e.g. model=svm")
