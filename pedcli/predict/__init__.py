"""Long-term pedestrian trajectory prediction: Kalman tracking, the hybrid automaton
(Algorithm 1 of Jayaraman et al. 2020) and the constant-velocity baseline."""
