# @package _global_
# Table 6: the GAN with 40 labeled per material (4 %) and a growing unlabeled pool.
# The GAN is handed only its pool (40 labeled + u unlabeled per material), but the paper keeps
# its epoch at floor(training fold / batch) iterations (the pool is repeated): that length is
# set here, explicitly, from the data's size and the model's batch size.
defaults:
  - override /model: gan
  - override /protocol: kfold
table: 6
labeled_pct: 4
model:
  iterations_per_epoch: ${paper_epoch_iterations:${data.objects_per_material},${data.touches_per_object},${model.batch_size}}
hydra:
  sweeper:
    params:
      modality: force_temperature,force_temperature_contact_mic
      unlabeled_per_class: 0,40,80,160,320,640,960
