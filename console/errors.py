"""The one exception type for user mistakes (bad arguments, bad files).

The CLI turns a ``UserError`` into a one-line message and exit code 2; the console turns it into a
notification. Anything else is a bug and keeps its traceback.
"""


class UserError(Exception):
    """A problem the user can fix: the message names it in one line."""
