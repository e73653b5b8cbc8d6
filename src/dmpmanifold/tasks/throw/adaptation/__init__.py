"""tasks/throw/adaptation"""
