"""PyBullet 5-DoF writing arm driven by Cartesian velocity commands, with pen, paper and ink trace."""
