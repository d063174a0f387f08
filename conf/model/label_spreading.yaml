# Semi-supervised baseline the paper did not run. The k-NN kernel keeps the graph sparse
# (6,000 x 6,000 dense RBF affinities on 1,200-d standardised features are nearly all zero
# at sklearn's default gamma, and cost ~300 MB).
_target_: sklearn.semi_supervised.LabelSpreading
kernel: knn
n_neighbors: 7
alpha: 0.2
max_iter: 100
