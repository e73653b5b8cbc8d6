"""task stage of dmpmanifold."""
