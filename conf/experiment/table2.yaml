# @package _global_
# Table 2: the supervised SVM and MLP on stratified 6-fold.
defaults:
  - override /protocol: kfold
table: 2
hydra:
  sweeper:
    params:
      model: svm,mlp
      modality: force_temperature,force_temperature_contact_mic
      labeled_pct: 1,2,4,8,16,50,100
