"""Trajectory prediction metrics (ADE, FDE, RMSE, minADE_K, minFDE_K) and Fig. 6 plots."""
