# @package _global_
# Table 5: the GAN, fully labeled, over contact durations. Force, temperature and
# force+temperature vary the force/temperature window (0.2 s microphone); the microphone
# alone varies its own window (4 s force/temperature). window_step indexes the schedules
# in mrbench.config (TABLE5_FT_SECONDS, TABLE5_MIC_SECONDS): 4 x 7 = 28 grid points.
defaults:
  - override /model: gan
  - override /protocol: kfold
table: 5
labeled_pct: 100
window_step: 0
ft_seconds: ${table5_window:${modality.name},${window_step},ft}
mic_seconds: ${table5_window:${modality.name},${window_step},mic}
hydra:
  sweeper:
    params:
      modality: force,temperature,force_temperature,contact_mic
      window_step: 0,1,2,3,4,5,6
