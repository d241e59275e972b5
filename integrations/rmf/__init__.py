"""An Open-RMF fleet adapter (EasyFullControl) for MobiKa robots, written against their public API only."""
