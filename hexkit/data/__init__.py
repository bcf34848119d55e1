"""Package data: the generated SRS URDF (``srs_hexapod.urdf``)."""
