"""Frame tokenizer stage (paper Sec. 3.1): conv autoencoder + FSQ; ``model`` (nn.Module),
``module`` (LightningModule), ``data`` (frames data module), ``quality`` (the quality bar)."""
