"""The two compiled signatures every kernel and every controller share.

A *field* computes the plant's state derivative from the state and the applied input; a *law*
computes the input (and the derivative of the controller's own states, if it has any) from the
state. Both return 0 on success and a nonzero code when evaluated outside their domain. Kernels
take them as first-class function values, so one cached kernel serves every controller.
"""

from numba import types

f64 = types.float64
vec = types.float64[::1]

#: field(t, s, u, p, ds) -> status: writes ds[0:n_plant]
FIELD_SIG = types.int64(f64, vec, vec, vec, vec)
#: law(t, s, p, u, ds) -> status: writes u[0:n_inputs] and ds[n_plant:] (controller states)
LAW_SIG = types.int64(f64, vec, vec, vec, vec)

FieldType = types.FunctionType(FIELD_SIG)
LawType = types.FunctionType(LAW_SIG)

#: a law's return code when the state is outside its domain
OUT_OF_DOMAIN = 1


class CompiledFunction(types.WrapperAddressProtocol):
    """A compiled function handed to a kernel by address.

    Passing the numba dispatcher itself works too, but numba then re-derives its address at
    every kernel call; this object derives it once.
    """

    def __init__(self, dispatcher, signature):
        from numba.experimental.function_type import _get_wrapper_address

        self.dispatcher = dispatcher  # keeps the compiled code alive
        self._signature = signature
        self._address = _get_wrapper_address(dispatcher, signature)

    def __wrapper_address__(self):
        return self._address

    def signature(self):
        return self._signature


_COMPILED: dict[tuple[int, str], object] = {}


def by_address(dispatcher, signature):
    """The fastest form of a compiled function to hand a kernel (falls back to the dispatcher)."""
    key = (id(dispatcher), id(signature))
    if key not in _COMPILED:
        from ._interrupt import watched

        with watched():  # compiles the function on first use
            try:
                _COMPILED[key] = CompiledFunction(dispatcher, signature)
            except (ImportError, AttributeError, TypeError):  # numba moved the private helper
                _COMPILED[key] = dispatcher
    return _COMPILED[key]


_ADDRESSES: dict[tuple[int, int], tuple[object, int]] = {}


def address_of(dispatcher, signature) -> int:
    """The address of the C wrapper of a compiled function for signature (compiling it on first
    use), as the kernels' drivers take it: an integer, which a call unboxes without running any
    Python code. The dispatcher is kept alive here, so the address stays valid."""
    key = (id(dispatcher), id(signature))
    if key not in _ADDRESSES:
        from numba.experimental.function_type import _get_wrapper_address

        from ._interrupt import watched

        with watched():  # compiles the function on first use
            _ADDRESSES[key] = (dispatcher, _get_wrapper_address(dispatcher, signature))
    return _ADDRESSES[key][1]
