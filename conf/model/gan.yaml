# The method under test, with the paper's values (PROTOCOL.md); every one can be overridden,
# e.g. `model.precision=bfloat16` or `model.epochs=10`. The run sets `random_state` (from `seed`)
# and `device` itself. `precision: auto` is bfloat16 where the CPU has bf16 matmuls, else float32.
_target_: mrbench.gan.GANClassifier
noise_dim: 100
gen_hidden: [500, 500]
gen_bn_eps: 2.0e-5
gen_bn_momentum: 0.9
disc_hidden: [1000, 500, 250, 250, 250]
input_noise_std: 0.3
hidden_noise_std: 0.5
learning_rate: 6.0e-4
beta1: 0.5
beta2: 0.999
batch_size: 50
epochs: 100
iterations_per_epoch: null
unlabeled_weight: 1.0
feature_layer: -1
precision: float32
# The authors' code differs in two ways (README, Parity with the original); their behaviour:
# adam_steps=shared (one Adam counter for both networks), labeled_tail=first.
adam_steps: per_network
labeled_tail: all
