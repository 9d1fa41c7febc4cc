"""Training and evaluation of hexrun policies against the open-loop gait (stable-baselines3)."""
