"""Go for Video-GoBench (paper Sec. 3, supplement C): rules, GTP engines, SGF, renderer, reader."""
