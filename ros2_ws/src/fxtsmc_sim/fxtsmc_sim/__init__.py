"""PyBullet plant, 3-DOF arm model, references, perturbations, scenarios and the in-process closed loop."""
