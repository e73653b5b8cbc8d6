"""tasks/throw/study"""
