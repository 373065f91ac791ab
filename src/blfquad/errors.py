"""The one exception the library raises for bad input (a leaf module: everything may import it)."""


class ConfigError(ValueError):
    """Bad input: the message is one line naming the key and what is allowed."""


def one_line(message: str) -> str:
    """``message`` as one printable line: each character that is not printable (a control character, and so every
    one that ``str.splitlines`` breaks at: ``\\n``, ``\\x1e``, ``\\u2028`` ...) written as its escape, as ``repr``
    writes it. A value the user typed with such a character is then shown, not obeyed."""
    return "".join(c if c.isprintable() else repr(c)[1:-1] for c in message)
