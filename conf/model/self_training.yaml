# Semi-supervised baseline the paper did not run: self-training around the paper's SVM.
# Self-training ranks pseudo-labels by predict_proba; scikit-learn >= 1.9 deprecates
# SVC(probability=True) for CalibratedClassifierCV(SVC(), ensemble=False), the same Platt
# scaling. cv: 2 keeps it usable with 1 % labels (10 per class).
_target_: sklearn.semi_supervised.SelfTrainingClassifier
estimator:
  _target_: sklearn.calibration.CalibratedClassifierCV
  estimator:
    _target_: sklearn.svm.SVC
    kernel: rbf
    C: 1.0
  method: sigmoid
  cv: 2
  ensemble: false
threshold: 0.75
criterion: threshold
max_iter: 10
