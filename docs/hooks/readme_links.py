"""MkDocs hook: the site's home page is README.md (docs/index.md includes it), whose links are
relative to the repository root; on the site they point into docs/ or, for files outside it,
to the repository."""

import os
import re

REPO = "https://github.com/clutch-env/clutch-env/blob/main/"


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri != "index.md":
        return markdown
    if markdown.strip() == '--8<-- "README.md"':  # included here, so that its links can be rewritten
        root = os.path.dirname(config.config_file_path)
        with open(os.path.join(root, "README.md"), encoding="utf-8") as f:
            markdown = f.read()

    def link(m):
        target = m.group(2)
        if target.startswith("docs/"):
            target = target[len("docs/"):]
        elif not re.match(r"[a-z]+:|#", target):
            target = REPO + target
        return f"{m.group(1)}({target})"

    return re.sub(r"(\]\s*)\(([^)\s]+)\)", link, markdown)
