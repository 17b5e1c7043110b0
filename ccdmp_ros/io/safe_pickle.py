# Copyright 2026 ccdmp_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Pickles of numpy arrays, read without running code the file names.

A pickle can call any importable function (``os.system``) while it loads. Recorded data sets such
as the dynamic handover dataset come as pickles of dicts of numpy arrays; :func:`load_numpy_pickle`
reads them with an unpickler whose ``find_class`` admits only what such a pickle needs
(:data:`ALLOWED`: numpy's array reconstruction, ``ndarray`` and ``dtype``) and refuses anything else
with a :class:`CCDMPError` naming it. Plain containers, numbers and strings need no class. That
reads pickles of protocols 3 and 4 (the dataset's); protocol 2 pickles bytes through
``_codecs.encode`` and protocol 5 arrays through ``numpy._core.numeric._frombuffer``, both refused.
"""
from __future__ import annotations

import os
import pickle

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["ALLOWED", "load_numpy_pickle"]

#: The only globals a pickle may name: (module, name).
ALLOWED = frozenset({
    ("numpy.core.multiarray", "_reconstruct"),
    ("numpy._core.multiarray", "_reconstruct"),
    ("numpy", "ndarray"),
    ("numpy", "dtype"),
})


class _NumpyUnpickler(pickle.Unpickler):
    """An unpickler that resolves only the globals of :data:`ALLOWED`."""

    def find_class(self, module: str, name: str) -> object:
        if (module, name) not in ALLOWED:
            raise CCDMPError(f"pickle names {module}.{name}, which is not a numpy array part: refused "
                             "(only numpy arrays, containers, numbers and strings are read)")
        return super().find_class(module, name)


def load_numpy_pickle(path: str | os.PathLike) -> object:
    """
    Return the object of the pickle at ``path``, which may hold only numpy arrays and plain values.

    Raises
    ------
    CCDMPError
        When the pickle names any other global (a function, a class) or is not a valid pickle.

    """
    with open(path, "rb") as f:
        try:
            return _NumpyUnpickler(f).load()
        except CCDMPError as exc:
            raise CCDMPError(f"{path}: {exc}") from None
        except (pickle.UnpicklingError, EOFError, ValueError, TypeError, AttributeError, IndexError,
                ImportError, KeyError) as exc:
            raise CCDMPError(f"{path}: not a readable pickle of numpy arrays ({type(exc).__name__}: "
                             f"{str(exc).splitlines()[0] if str(exc) else ''})") from None
