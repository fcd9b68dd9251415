"""Section 4 of Zhang and Wei (2014), reproduced: the printed values and the comparison."""
