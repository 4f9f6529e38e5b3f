"""The narrator: why / how / why-not sentences about a plan, in the words of the
phrasebook (``deductive_fold/explain/*.json``), with every number taken from the plan and
its models."""

from .narrate import Narration, Sentence, how, why, why_not  # noqa: F401
from .phrasebook import Phrasebook, packaged_phrasebook  # noqa: F401
