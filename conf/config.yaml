# mrbench: one grid point = data x modality set x model x protocol x labeled fraction.
# Every scalar below can be set on the command line, e.g. `python -m mrbench labeled_pct=4`.
defaults:
  - mrbench_schema
  - data: sim
  - modality: force_temperature
  - model: gan
  - protocol: kfold
  - profile: paper
  - _self_

seed: 0                     # folds, labeled selection and model initialisation
labeled_pct: 100            # percent of each material's training touches that keep their label
unlabeled_per_class: null   # table 6: unlabeled pool size per material (null: whole training fold)
ft_seconds: 4.0             # force/temperature window after contact
mic_seconds: 0.2            # microphone window centred on contact
table: null                 # which paper table a sweep fills (set by experiment/tableN)
force: false                # rerun even if the store holds a finished run with the same key
device: auto                # cpu | cuda | auto, for models that take it
batch_folds: auto           # train all folds as one stacked model where the model offers it (auto: on a GPU, or where make bench measured it faster on this CPU)
threads: null               # torch threads for this process (null: the idle cores, capped by what make bench found useful)
fold_jobs: auto             # processes fitting folds in parallel for CPU baselines (auto: one per core on data of 1,000 touches or more, else serial; 1: serial)
stale_hours: 12             # a RUNNING run from another host with no heartbeat for this long is dead
experiment_name: mrbench    # MLflow experiment
cache_dir: .cache/mrbench   # feature cache (keyed by data fingerprint, windows and modality set)

hydra:
  run:
    dir: outputs/${now:%Y-%m-%d}/${now:%H-%M-%S}
  sweep:
    dir: multirun/${now:%Y-%m-%d}/${now:%H-%M-%S}
  job:
    chdir: false
  callbacks:
    store:
      _target_: mrbench.store_callback.StoreCallback
