"""Learning: training worlds, the IPO/PPO trainer, the SB3 baselines, trained policies."""
