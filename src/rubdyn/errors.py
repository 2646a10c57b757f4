"""Exceptions that reach the user as one clear line (the CLI prints them, exit 2)."""


class RubdynError(Exception):
    """Base of every error rubdyn reports to a user."""


class ConfigError(RubdynError, ValueError):
    """Bad input: names the field and the allowed range.

    ``argument`` is the name of the function argument the message starts
    with (e.g. ``"step"``), so a caller that took the value under another
    name (the CLI's ``--step``) can say it in its own words (`renamed`).
    """

    def __init__(self, message: str, argument: str | None = None):
        super().__init__(message)
        self.argument = argument

    def renamed(self, names: dict[str, str]) -> "ConfigError":
        """This error with the argument names of ``names`` (whole words) replaced by the caller's names.

        Only errors that carry an ``argument`` are rewritten: their text is
        built by rubdyn, so the names in it are the function's arguments.
        """
        import re

        if self.argument not in names:
            return self
        pattern = re.compile(r"(?<![-\w.])(" + "|".join(map(re.escape, names)) + r")(?![-\w])")
        return ConfigError(pattern.sub(lambda m: names[m.group(1)], str(self)), names[self.argument])


SHOWN_LENGTH = 60  # longest echo of a user value in a message
_BIG_INT_BITS = 190  # about 57 decimal digits
_PRINTABLE_INT_BITS = 13_000  # Python refuses to print integers of more than 4300 digits


def shown(value: object, limit: int = SHOWN_LENGTH) -> str:
    """A user's value as a message echoes it: at most ``limit`` characters, cut with ``...``.

    Floats print as ``repr`` (at most 24 characters); integers with more
    digits than fit say how many they have; strings, lists and tables are
    cut, so a 10 MB string or a 300-digit number never fills a terminal.
    """
    import reprlib

    if isinstance(value, bool) or value is None:
        return repr(value)
    if isinstance(value, int) and value.bit_length() > _BIG_INT_BITS:
        if value.bit_length() > _PRINTABLE_INT_BITS:
            return "an integer of more than 4000 digits"
        return f"an integer of {len(str(abs(value)))} digits"
    if isinstance(value, float):
        return repr(value)
    short = reprlib.Repr()
    short.maxstring = short.maxother = short.maxlong = limit
    short.maxlevel, short.maxlist, short.maxtuple, short.maxdict, short.maxset = 3, 6, 6, 4, 6
    try:
        text = short.repr(value)
    except (ValueError, RecursionError):  # e.g. an integer too long to convert inside a list
        return f"a {type(value).__name__} too large to show"
    return text if len(text) <= limit else text[: limit - 3] + "..."
