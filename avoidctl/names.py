"""The relationships and Dominance levels, as plain enums: shared by the profile models
and the CLI's options without importing pydantic at start-up."""

from enum import StrEnum


class RelationshipName(StrEnum):
    stranger = "stranger"
    acquaintance = "acquaintance"
    friend = "friend"
    partner = "partner"


class Dominance(StrEnum):
    low = "low"
    medium = "medium"
    high = "high"
