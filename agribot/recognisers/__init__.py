"""Recognisers behind one protocol: scripted fakes, the simulator oracle, neural models."""

from agribot.recognisers.base import (
    Estimate,
    Recogniser,
    RecogniserContext,
    build_recogniser,
    register_recogniser,
)

__all__ = ["Estimate", "Recogniser", "RecogniserContext", "build_recogniser", "register_recogniser"]
