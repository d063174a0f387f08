# Leave-one-object-out (LeaveOneGroupOut, groups = objects): 72 folds on the full data.
name: loo
max_folds: null
