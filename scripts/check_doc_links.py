#!/usr/bin/env python3
"""Checks the relative links between the repository's Markdown documents (files and #anchors).
Usage: scripts/check_doc_links.py [ROOT]  (default: the repository root)."""
import re, os, sys, glob
root = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(os.path.abspath(__file__)), "..")
docs = [p for p in glob.glob(root+'/*.md')+glob.glob(root+'/docs/*.md')+glob.glob(root+'/data/*.md')]
def slugs(path):
    out=set(); t=open(path).read()
    t=re.sub(r"```.*?```","",t,flags=re.S)
    for m in re.finditer(r"^#{1,6} (.+)$", t, re.M):
        h=m.group(1).strip().lower()
        h=re.sub(r"[^\w\- ]","",h)
        out.add(h.replace(' ','-'))
    return out
bad=0
for d in docs:
    t=open(d).read(); t2=re.sub(r"```.*?```","",t,flags=re.S)
    for m in re.finditer(r"\]\(([^)\s]+)\)", t2):
        link=m.group(1)
        if re.match(r"[a-z]+://", link) or link.startswith('mailto:'): continue
        path, _, anchor = link.partition('#')
        target = os.path.normpath(os.path.join(os.path.dirname(d), path)) if path else d
        if not os.path.exists(target):
            print(f"{d}: missing file {link}"); bad+=1; continue
        if not os.path.realpath(target).startswith(os.path.realpath(root)):
            print(f"{d}: outside repo {link}"); bad+=1
        if anchor and target.endswith('.md') and anchor not in slugs(target):
            print(f"{d}: missing anchor {link}"); bad+=1
print("bad links:", bad, "in", len(docs), "documents")
sys.exit(1 if bad else 0)
