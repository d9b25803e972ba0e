"""Routes for the first guess: the visibility graph, its homotopy classes and the
guessed paths and step-1 problems built on them."""
