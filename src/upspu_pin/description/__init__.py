"""Robot descriptions: design parameters, xacro generation, the variant registry and loading."""
