"""Torch networks (gesture LSTM, ST-GCN, STS-GCN), their training, evaluation and weights."""
