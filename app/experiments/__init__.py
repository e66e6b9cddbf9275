"""The thesis's experiments as commands: ``vmp-studio experiment NAME --seed S --out DIR``."""
