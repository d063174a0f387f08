# Semi-supervised baseline the paper did not run: self-training around the paper's SVM
# (probability=True so it can rank its pseudo-labels by confidence).
_target_: sklearn.semi_supervised.SelfTrainingClassifier
estimator:
  _target_: sklearn.svm.SVC
  kernel: rbf
  C: 1.0
  probability: true
  random_state: 0
threshold: 0.75
criterion: threshold
max_iter: 10
