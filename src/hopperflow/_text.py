"""Plain-text tables: a right-aligned column that never runs into the one before it."""


def column(text: str, width: int) -> str:
    """``text`` right-aligned in ``width`` characters; one too wide for its column (a huge
    or tiny value) is set off by a space instead, so that two numbers never read as one."""
    return text.rjust(width) if len(text) < width else " " + text
