"""The package's exceptions share one base, and bad input is told apart from a fault by its class.

    SrmCosimError   every error the package raises on purpose
    UserError       input that cannot be used: a file, a map, an option, a value the user gave.
                    The command line reports it in one line and exits 2. It is a ValueError too,
                    so code written against the old classes still catches it.

Anything else that escapes a command, a plain ValueError included, is an internal error (exit 3).
"""

from __future__ import annotations


class SrmCosimError(Exception):
    """Base of every exception srm_cosim raises on purpose."""


class UserError(SrmCosimError, ValueError):
    """Input that cannot be used; the message names the input and says what is expected."""
