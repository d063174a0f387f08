# Modality set; features are concatenated in the paper's order (mrbench.features.MODALITIES).
name: temperature
