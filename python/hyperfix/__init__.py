"""hyperfix: where things are, from time differences of arrival."""

from hyperfix._core import InputError, __version__

__all__ = ["InputError", "__version__"]
