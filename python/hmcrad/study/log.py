"""The study's progress lines."""


def log(*a):
    print("study:", *a, flush=True)
