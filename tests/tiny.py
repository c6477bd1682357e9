"""The small training settings every short training test uses: a few hundred steps per stage, as
``run_curriculum.py --set`` arguments per algorithm."""

TINY = {
    "ppo": [
        "--set",
        "ppo.n_envs=2",
        "--set",
        "ppo.hyperparameters.n_steps=64",
        "--set",
        "ppo.hyperparameters.batch_size=64",
        "--set",
        "ppo.hyperparameters.n_epochs=2",
    ],
    "dqn": [
        "--set",
        "dqn.hyperparameters.learning_starts=50",
        "--set",
        "dqn.hyperparameters.batch_size=32",
        "--set",
        "dqn.hyperparameters.buffer_size=2000",
    ],
    "ddpg": [
        "--set",
        "ddpg.hyperparameters.learning_starts=50",
        "--set",
        "ddpg.hyperparameters.batch_size=32",
        "--set",
        "ddpg.hyperparameters.buffer_size=2000",
        "--set",
        "ddpg.hyperparameters.train_freq=50",
    ],
}
