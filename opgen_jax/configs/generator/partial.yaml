# generator=partial: The demonstration's own frames as the views (SPARTN's partial field).
generator: partial
