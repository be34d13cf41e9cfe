"""Gap-acceptance models: train and cross-validate the crossing-decision classifier.

The paper's section IV-A / V-A (Tables III and IV): a cubic-kernel SVM with Platt
probabilities against logistic regression and conditional-distribution baselines, evaluated
under the paper's random stratified 80/20 split and by participant, with drop-column and
permutation feature importance. The fitted model is saved as a :class:`GapModelBundle`.
"""

from pedcli.gapmodel.bundle import GapModelBundle, load_bundle, save_bundle

__all__ = ["GapModelBundle", "load_bundle", "save_bundle"]
