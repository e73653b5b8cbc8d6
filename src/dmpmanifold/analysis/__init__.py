"""analysis stage of dmpmanifold."""
