"""tslip-opt: periodic running gaits of the trunk-SLIP model by trajectory optimisation.

Stages (each importable alone): ``spec`` (YAML -> frozen problem) -> ``model`` (CasADi) ->
``transcription`` (multiple-shooting NLP) -> ``solve`` (IPOPT) -> ``solution`` (I/O) ->
``verify`` (re-simulation certificate) -> ``analysis`` -> ``report`` -> ``cli``.
"""
__version__ = "0.1.0"
