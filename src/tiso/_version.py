"""tiso's version (``tiso.__version__``), in a module of its own.

Modules that write it into their output (``tiso.io``, the command line)
read it from here: they are imported by the package's ``__init__``, which
therefore cannot be imported by them.
"""

__version__ = "0.1.0"
