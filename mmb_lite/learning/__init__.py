"""Learning the reward function's structure: reward set, learning automata, critic."""
