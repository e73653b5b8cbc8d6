"""study stage of dmpmanifold."""
