"""The RL layer on stable-baselines3: configurations, training, evaluation and reference policies."""
