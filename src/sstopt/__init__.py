"""sstopt: trajectory optimization for air-breathing hypersonic SSTO vehicles."""

__version__ = "0.1.0"
