# The paper's supervised SVM (PROTOCOL.md): RBF kernel, C = 1, on the runner's standardised
# labeled rows.
_target_: sklearn.svm.SVC
kernel: rbf
C: 1.0
gamma: scale
cache_size: 1000
