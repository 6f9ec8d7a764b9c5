"""Reports: figures (PNG) and tables written from model objects and solutions."""
