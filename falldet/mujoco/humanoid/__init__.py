"""Whole 3D humanoids of example-robot-data in MuJoCo: the model (``model.py``) and its standing support
(``support.py``)."""
