"""py_trees behaviours and the tree factory: agribot's mode machine."""
