"""Water-quality samples: where they come from, and the store that keeps them."""
