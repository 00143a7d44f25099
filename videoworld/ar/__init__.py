"""The auto-regressive transformer stage (paper Sec. 3.3): a Llama-style decoder over frame tokens
and LDM latent codes. ``model.py`` (plain nn.Module, KV cache), ``vocab.py`` (id ranges and
sequence layouts), ``generate.py`` (constrained batched decoding), ``module.py`` (LightningModule),
``data.py`` (token + code shards)."""
