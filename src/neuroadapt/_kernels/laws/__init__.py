"""The control-law kernels, one module per law.

Each module declares ``CODE`` (its number in the dispatch of :mod:`..controllers`),
``PARAMS`` (its parameter names in slot order, :mod:`..layout`) and its kernel(s).  The
Python side of a law — its configuration, the values of ``PARAMS``, its states — is
the module of the same name in :mod:`neuroadapt.laws`.
"""
