"""nsplan: neuro-symbolic task planning with language models and multi-level goal decomposition."""

from nsplan.errors import NsplanError

__version__ = "0.1.0"

__all__ = ["NsplanError", "__version__"]
