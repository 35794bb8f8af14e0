"""swarmgnn: decentralized robot-team controllers learned with graph neural networks."""

__version__ = "0.1.0"
