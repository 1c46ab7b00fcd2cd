"""PyBullet 5-DoF writing arm: Cartesian velocity commands, pen, paper and ink trace."""
