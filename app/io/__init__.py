"""Data in and out of the studio: file formats, shared by REST, the 3D studio and the CLI."""
