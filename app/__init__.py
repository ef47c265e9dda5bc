"""Teaching studio: programming a robot by demonstration with a muscle-driven accuracy channel."""

__version__ = "0.1.0"
