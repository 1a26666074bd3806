"""The interaction level's offline grounding, one concept per module.

- :mod:`planners.grounding.vocabulary`: the words it reads (categories, variants and attributes
  from the catalog, parts, landmarks, counts, exclusion markers, refused words);
- :mod:`planners.grounding.text`: normalising the text, the time budget, refusals, and splitting
  it into include and exclude clauses;
- :mod:`planners.grounding.references`: what a piece of text names (ids, categories, variant
  nouns and attributes, counts, parts, landmarks, "it");
- :mod:`planners.grounding.relations`: spatial and usage selection (near, within a distance,
  nearest / farthest N, a half of the room, most / least used);
- :mod:`planners.grounding.errors`: :class:`GroundingError`.

:mod:`planners.interaction` puts them together (``ground_instruction``, ``TaskSpec``).
"""
