"""The controllers as embedded C99 (``c/``), their export (``blfquad export c``) and software-in-the-loop flights
(``blfquad sil``): docs/flying-it.md. The C sources are package data (pyproject.toml), so an installed blfquad
exports them too."""
