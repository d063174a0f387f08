# The paper's "supervised discriminator" (PROTOCOL.md): the GAN's discriminator and noise,
# labeled rows only, MSE against one-hot targets, Keras' default Adam, batch 20, 100 epochs.
_target_: baselines.mlp.MLPClassifier
hidden: [1000, 500, 250, 250, 250]
input_noise_std: 0.3
hidden_noise_std: 0.5
loss: mse
learning_rate: 1.0e-3
batch_size: 20
epochs: 100
precision: float32
