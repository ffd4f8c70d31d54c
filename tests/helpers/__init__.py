"""What several test files share and is not a fixture: synthetic data, settings, the CLI runner.

Importable as ``helpers`` because ``[tool.pytest.ini_options] pythonpath`` puts ``tests/`` on
``sys.path``; the fixtures themselves live in ``tests/conftest.py``.
"""
