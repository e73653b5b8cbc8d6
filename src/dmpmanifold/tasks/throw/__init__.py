"""tasks/throw"""
