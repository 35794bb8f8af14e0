"""Tiny configs that several test modules train (seconds each on one core)."""

# DQN + gat_q on obstacle avoidance with 2 robots in 8 environments, 320 transitions.
TINY_DQN = {
    "name": "tiny",
    "seed": 0,
    "task": {
        "name": "obstacle_avoidance",
        "n_agents": 2,
        "num_envs": 8,
        "max_steps": 10,
        "options": {"shared_reward": False},
    },
    "model": {"name": "gat_q", "options": {"hidden": [8, 8], "head": [8]}},
    "learner": {"name": "dqn", "options": {"learning_starts": 16, "batch_size": 16, "buffer_size": 500}},
    "train": {"total_transitions": 320, "log_every": 80, "checkpoint_every": 160},
}
