"""The narrator: why / how / why-not sentences about a plan and what about its motion, in
the words of the phrasebook (``deductive_fold/explain/*.json``), with every number taken
from the plan (or the grounded plan, the execution) and its models."""

from .motion import what  # noqa: F401
from .narrate import Narration, Sentence, how, why, why_not  # noqa: F401
from .phrasebook import Phrasebook, packaged_phrasebook  # noqa: F401
