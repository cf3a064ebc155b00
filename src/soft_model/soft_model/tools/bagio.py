"""Moved to :mod:`soft_model.bags` (typestore, reader, writer, recovery, ``read_experiment``).

This alias keeps imports of branches still in flight working; new code imports ``soft_model.bags``.
"""

from soft_model.bags import (  # noqa: F401
    LATCHED_QOS,
    TOPIC_TYPES,
    BagError,
    ContractBagWriter,
    Experiment,
    RawMessage,
    deserialize,
    new_message,
    read_experiment,
    typestore,
)
