"""The values Jayaraman et al. (2020) publish, to print beside ours (never in place of them).

Sources (the paper, section V): Table III (gap acceptance models), Table IV (SVM with one
feature removed), section V-C (KL divergence of the accepted-gap CDFs, walking speeds). Fig. 5
and Fig. 6 are figures only: the paper gives no numbers for the trajectory errors.
"""

from __future__ import annotations

CITATION = ("Jayaraman, Robert, Yang, Pradhan, Tilbury (2020), Analysis and Prediction of "
            "Pedestrian Crosswalk Behavior during Automated Vehicle Interactions, ICRA")

# Table III: accuracy, precision, recall, F1 on the random 80/20 split, 30 participants
TABLE_III: dict[str, dict[str, float]] = {
    "svm": {"accuracy": 0.88, "precision": 0.75, "recall": 0.73, "f1": 0.74},
    "logreg": {"accuracy": 0.79, "precision": 0.71, "recall": 0.52, "f1": 0.60},
    "cpd": {"accuracy": 0.76, "precision": 0.66, "recall": 0.51, "f1": 0.56},
}
MODEL_NAMES = {"svm": "Support Vector Machine (cubic)", "logreg": "Logistic Regression",
               "cpd": "Probability Distributions", "gb": "Gradient Boosting (beyond the paper)"}
TABLE_III_PROTOCOL = ("stratified random 80/20 split of 1703 gaps (508 accepted) of 30 VR "
                      "participants")

# Table IV: the SVM's metrics with each feature removed, in the paper's order of importance
TABLE_IV: dict[str, dict[str, float]] = {
    "av_distance_m": {"accuracy": 0.85, "precision": 0.74, "recall": 0.55, "f1": 0.63},
    "cw_distance_m": {"accuracy": 0.86, "precision": 0.71, "recall": 0.66, "f1": 0.69},
    "curb_distance_m": {"accuracy": 0.86, "precision": 0.71, "recall": 0.71, "f1": 0.71},
    "wait_time_s": {"accuracy": 0.87, "precision": 0.72, "recall": 0.72, "f1": 0.72},
    "av_speed_mps": {"accuracy": 0.88, "precision": 0.78, "recall": 0.68, "f1": 0.73},
    "ped_speed_mps": {"accuracy": 0.87, "precision": 0.74, "recall": 0.71, "f1": 0.73},
    "gaze_ratio": {"accuracy": 0.88, "precision": 0.76, "recall": 0.75, "f1": 0.75},
}
FEATURE_NAMES = {"av_distance_m": "AV distance", "cw_distance_m": "CW distance",
                 "curb_distance_m": "Curb distance", "wait_time_s": "Wait time",
                 "av_speed_mps": "AV speed", "ped_speed_mps": "Ped. speed",
                 "gaze_ratio": "Gaze ratio"}

# Section V-C
KL_DIVERGENCE = 0.17  # accepted-gap CDF, VR study vs Yannis et al. (2013)
KL_REFERENCE = "Yannis et al. (2013)"
WALKING_SPEED_MPS = {
    "vr_sidewalk": 1.52, "vr_crossing": 1.68,  # the paper's VR study
    "real_sidewalk": 1.48, "real_crossing": 1.58,  # real world, the paper's reference [33]
}
