# @package _global_
# Table 3: the GAN on leave-one-object-out.
defaults:
  - override /model: gan
  - override /protocol: loo
table: 3
hydra:
  sweeper:
    params:
      modality: force_temperature,force_temperature_contact_mic
      labeled_pct: 1,4,16,50,100
