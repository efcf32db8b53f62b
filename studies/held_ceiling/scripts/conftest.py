"""The working scripts here are not tests: they run at import with command-line arguments
(``prefix_test.py`` matches pytest's ``*_test.py`` pattern). pytest collects nothing in this folder."""

collect_ignore_glob = ["*.py"]
