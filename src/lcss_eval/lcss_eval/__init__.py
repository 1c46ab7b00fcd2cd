"""LCSS, DTW and Frechet evaluation of written trajectories, and the whole experiment runner."""
