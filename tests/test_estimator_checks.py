"""scikit-learn's own estimator checks on the GAN and the MLP (small networks for speed)."""

import pytest
from sklearn.utils.estimator_checks import check_param_validation, parametrize_with_checks

from baselines.mlp import MLPClassifier
from mrbench.gan import GANClassifier

SMALL_GAN = GANClassifier(
    disc_hidden=(32, 16), gen_hidden=(16, 16), noise_dim=8, epochs=15, batch_size=20,
    random_state=0, device="cpu",
)
SMALL_MLP = MLPClassifier(hidden=(32, 16), epochs=15, batch_size=20, random_state=0, device="cpu")


def expected_failed_checks(estimator):
    """Checks that cannot apply, by name, with the reason."""
    return {
        "check_classifiers_classes": (
            "uses -1 as a class label (binary y in {-1, 1}); in scikit-learn's semi-supervised "
            "convention, which both estimators follow, -1 marks an unlabeled row (the MLP drops "
            "such rows, the GAN uses them as unlabeled data), so the check's premise does not hold"
        ),
    }


@parametrize_with_checks([SMALL_GAN, SMALL_MLP], expected_failed_checks=expected_failed_checks)
def test_sklearn_estimator_checks(estimator, check):
    check(estimator)


@pytest.mark.parametrize("estimator", [SMALL_GAN, SMALL_MLP], ids=lambda e: type(e).__name__)
def test_sklearn_param_validation_check(estimator):
    """scikit-learn's own check that every constraint is enforced (not in the generated set)."""
    check_param_validation(type(estimator).__name__, estimator)
