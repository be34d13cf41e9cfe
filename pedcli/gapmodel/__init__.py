"""Gap-acceptance models: train and cross-validate the crossing-decision classifier.

The paper's section IV-A / V-A (Tables III and IV): a cubic-kernel SVM labelled by its
decision function (Platt probabilities beside) against logistic regression and the authors'
conditional-probability baseline, evaluated under the paper's random stratified 80/20 split,
by participant and by crossing, with drop-column and permutation feature importance. The
fitted model is saved as a :class:`GapModelBundle`. See docs/gapmodel.md.
"""

from pedcli.gapmodel.bundle import GapModelBundle, load_bundle, save_bundle

__all__ = ["GapModelBundle", "load_bundle", "save_bundle"]
