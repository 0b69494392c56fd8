"""The seed-002 dynamic-gesture recogniser: synthetic clips, angle features, LSTM, baselines."""
