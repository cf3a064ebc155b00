"""Bags: the one typestore, reader, writer and crash-tolerant recovery of every tool.

- :mod:`~soft_model.bags.typestore`: the rosbags Jazzy typestore, CDR (de)serialization, zero messages;
- :mod:`~soft_model.bags.reader`: every readable message of a bag, intact or cut, and where it was cut;
- :mod:`~soft_model.bags.recovery`: the mcap library's stream reader over a damaged file;
- :mod:`~soft_model.bags.writer`: contract bags, and the recorder's crash-safe flushing writer;
- :mod:`~soft_model.bags.experiment`: a contract bag as arrays (``read_experiment``).

No rclpy anywhere in the package.
"""

from soft_model.bags.errors import BagError
from soft_model.bags.experiment import Experiment, read_experiment
from soft_model.bags.raw import RawMessage
from soft_model.bags.reader import BagCut, BagMessages, read_messages
from soft_model.bags.recovery import recover_mcap
from soft_model.bags.typestore import LATCHED_QOS, TOPIC_TYPES, deserialize, new_message, typestore
from soft_model.bags.writer import ContractBagWriter, IncrementalWriter

__all__ = [
    "LATCHED_QOS",
    "TOPIC_TYPES",
    "BagCut",
    "BagError",
    "BagMessages",
    "ContractBagWriter",
    "Experiment",
    "IncrementalWriter",
    "RawMessage",
    "deserialize",
    "new_message",
    "read_experiment",
    "read_messages",
    "recover_mcap",
    "typestore",
]
