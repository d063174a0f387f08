# @package _global_
# Table 6: the GAN with 40 labeled per material (4 %) and a growing unlabeled pool.
defaults:
  - override /model: gan
  - override /protocol: kfold
table: 6
labeled_pct: 4
hydra:
  sweeper:
    params:
      modality: force_temperature,force_temperature_contact_mic
      unlabeled_per_class: 0,40,80,160,320,640,960
