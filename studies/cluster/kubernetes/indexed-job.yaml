# A sharded Monte Carlo run as a Kubernetes Indexed Job: pod K of N runs shard
# K/N (JOB_COMPLETION_INDEX) and writes its part to a shared volume; when the
# Job completes, run the merge once: the Job commented out at the end of this
# file (uncomment it into merge-job.yaml), or `gyrotol merge` by hand on the
# volume. The image holds the gyrotol binary and the study.
#   kubectl apply -f indexed-job.yaml
#   kubectl wait --for=condition=complete job/gyrotol-shards --timeout=24h
#   kubectl apply -f merge-job.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: gyrotol-shards
spec:
  completionMode: Indexed
  completions: 8          # N, the number of shards: also in --shard below
  parallelism: 8
  backoffLimit: 4         # a failed pod is retried; its part is rewritten whole
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: registry.example.com/gyrotol:latest
          command: ["/bin/sh", "-c"]
          args:
            - >-
              exec gyrotol run /studies/mg4_bench.toml
              --shard "$JOB_COMPLETION_INDEX/8"
              --out /results/parts --backend cpu --quiet --force --threads 2
          resources:
            # --threads matches the CPU limit: gyrotol otherwise uses every core of the node.
            requests: { cpu: "2", memory: 1Gi }
            limits: { cpu: "2", memory: 2Gi }
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: gyrotol-results }   # ReadWriteMany
# merge: a Job to run once gyrotol-shards has completed
# apiVersion: batch/v1
# kind: Job
# metadata:
#   name: gyrotol-merge
# spec:
#   template:
#     spec:
#       restartPolicy: Never
#       containers:
#         - name: merge
#           image: registry.example.com/gyrotol:latest
#           command: ["gyrotol", "merge", "/results/parts", "--out", "/results/mg4_bench", "--force"]
#           volumeMounts:
#             - { name: results, mountPath: /results }
#       volumes:
#         - name: results
#           persistentVolumeClaim: { claimName: gyrotol-results }
