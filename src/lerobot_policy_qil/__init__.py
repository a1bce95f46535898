"""Quantized Imitation Learning (QIL) as a LeRobot policy plugin (`--policy.type=qil`)."""

from .configuration_qil import QILConfig
from .modeling_qil import QILPolicy
from .processor_qil import make_qil_pre_post_processors

__all__ = ["QILConfig", "QILPolicy", "make_qil_pre_post_processors"]
