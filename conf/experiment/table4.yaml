# @package _global_
# Table 4: the supervised SVM and MLP on leave-one-object-out.
defaults:
  - override /protocol: loo
table: 4
hydra:
  sweeper:
    params:
      model: svm,mlp
      modality: force_temperature,force_temperature_contact_mic
      labeled_pct: 1,4,16,50,100
