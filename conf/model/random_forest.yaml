# Any scikit-learn classifier is a baseline through a config alone: this file is the proof.
_target_: sklearn.ensemble.RandomForestClassifier
n_estimators: 200
n_jobs: 1
