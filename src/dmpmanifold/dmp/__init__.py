"""dmp stage of dmpmanifold."""
