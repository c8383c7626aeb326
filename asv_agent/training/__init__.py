"""Learning: DQL/DDQL and REINFORCE on the batched simulator, checkpoints, export with a card.

Start at `asv_agent.training.run.train`; every hyperparameter is in `config.TrainConfig`.
See docs/training.md.
"""
