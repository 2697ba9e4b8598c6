about: 'a billion-laughs alias bomb: refused before it is expanded'
fails_at: parse
failing: []
fragments:
- dataset.yaml, line 8
- YAML anchor '&a' is not allowed
- no '&name' anchors or '*name' aliases
