"""reduction: articulated assembly -> eigensolves -> selection -> P&A / EP&A -> reassembly."""
