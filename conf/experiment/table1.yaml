# @package _global_
# Table 1: the GAN on stratified 6-fold, all seven modality sets x labeled fractions.
defaults:
  - override /model: gan
  - override /protocol: kfold
table: 1
hydra:
  sweeper:
    params:
      modality: force,temperature,contact_mic,force_temperature,force_contact_mic,temperature_contact_mic,force_temperature_contact_mic
      labeled_pct: 1,2,4,8,16,50,100
